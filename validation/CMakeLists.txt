# calica_validation: suites, simulation-in-the-loop runner, checkerboard baseline, reports, gate.
add_library(calica_validation
  checkerboard.cc
  checkerboard_opencv.cc
)
target_link_libraries(calica_validation
  PUBLIC calica_core
  PRIVATE calica_scenes Ceres::ceres ${OpenCV_LIBS} nlohmann_json::nlohmann_json)

# report.html (report_html.*) and its overlay images (overlay.*). The page's
# script and style and the vendored uPlot (assets/js/uplot/, MIT) are embedded
# into the library at build time, so a report is self-contained and the binary
# needs no assets folder at run time; the embedded copies follow the files.
target_sources(calica_validation PRIVATE report_html.cc overlay.cc)
target_link_libraries(calica_validation PUBLIC opencv_imgproc)  # cv::COLORMAP_* in overlay.h
function(calica_embed_file symbol input)
  set(output "${CMAKE_CURRENT_BINARY_DIR}/embedded/${symbol}.cc")
  add_custom_command(OUTPUT "${output}"
    COMMAND ${CMAKE_COMMAND} -DINPUT=${input} -DOUTPUT=${output} -DSYMBOL=${symbol}
            -P "${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake"
    DEPENDS "${input}" "${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake"
    COMMENT "Embedding ${input}" VERBATIM)
  target_sources(calica_validation PRIVATE "${output}")
endfunction()
file(MAKE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/embedded")
calica_embed_file(kUplotJs "${CALICA_ASSETS_DIR}/js/uplot/uPlot.iife.min.js")
calica_embed_file(kUplotCss "${CALICA_ASSETS_DIR}/js/uplot/uPlot.min.css")
calica_embed_file(kUplotLicense "${CALICA_ASSETS_DIR}/js/uplot/LICENSE")
calica_embed_file(kReportPageJs "${CMAKE_CURRENT_SOURCE_DIR}/report_page.js")
calica_embed_file(kReportPageCss "${CMAKE_CURRENT_SOURCE_DIR}/report_page.css")

# Suites, scoring, report.json and the gate: torch-free, so their bad-input
# tests also run in the sanitizer tree (CALICA_BUILD_NET=OFF); the tracker's
# options are checked by the torch-free calica_tracker.
target_sources(calica_validation PRIVATE suite.cc frame_record.cc gate_metrics.cc scoring.cc report.cc board_baseline.cc shard.cc)
target_link_libraries(calica_validation PUBLIC calica_scenes calica_tracker PRIVATE yaml-cpp)
# The simulation-in-the-loop runner needs the predictor and tracker (calica_net).
if(CALICA_BUILD_NET)
  target_sources(calica_validation PRIVATE runner.cc refine_measurement.cc stand_in_predictors.cc scene_probes.cc)
  target_link_libraries(calica_validation PUBLIC calica_net PRIVATE calica_sim calica_refine fmt::fmt)
  target_compile_definitions(calica_validation PRIVATE CALICA_KITTI_DEFAULT_ROOT="${CALICA_KITTI_ROOT}")
endif()
