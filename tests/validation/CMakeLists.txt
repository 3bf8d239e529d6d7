calica_add_test(validation checkerboard checkerboard_test.cc LIBS calica_validation calica_core ${OpenCV_LIBS})
# Rendered, noise-free boards through `calica sim` and the baseline (issue 6 acceptance).
calica_add_test(validation checkerboard_render checkerboard_render_test.cc
  LIBS calica_validation calica_sim calica_scenes calica_core nlohmann_json::nlohmann_json ${OpenCV_LIBS})

# report.html and overlays. The fixture (a generated, realistic report.json)
# is shared by the structure test and the Chromium test.
add_library(calica_report_fixture STATIC report_fixture.cc)
target_link_libraries(calica_report_fixture PUBLIC calica_validation calica_core ${OpenCV_LIBS})
calica_add_test(validation report_html report_html_test.cc LIBS calica_report_fixture)
calica_add_test(validation overlay overlay_test.cc LIBS calica_validation calica_core ${OpenCV_LIBS})
calica_add_test(validation report_chromium report_chromium_test.cc LIBS calica_report_fixture LABELS report)
# Suites, scoring and the gate: torch-free, also in the sanitizer tree.
calica_add_test(validation suite suite_test.cc LIBS calica_validation LABELS badinput)
calica_add_test(validation gate gate_test.cc LIBS calica_validation LABELS badinput)
calica_add_test(validation scoring scoring_test.cc LIBS calica_validation)
# `calica validate` end to end (the command exists only with the net).
if(CALICA_BUILD_NET)
  calica_add_test(validation validate validate_test.cc LIBS nlohmann_json::nlohmann_json LABELS badinput)
  target_compile_definitions(test_validation_validate PRIVATE CALICA_EXE="$<TARGET_FILE:calica>")
  add_dependencies(test_validation_validate calica)
  calica_add_test(validation refine_measurement refine_measurement_test.cc LIBS calica_validation calica_refine calica_tracker)
endif()
# Camera models other than the USM through `calica sim` and the baseline.
calica_add_test(validation checkerboard_models checkerboard_models_test.cc
  LIBS calica_validation calica_sim calica_scenes calica_core nlohmann_json::nlohmann_json ${OpenCV_LIBS})
