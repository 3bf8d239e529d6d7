calica_add_test(validation checkerboard checkerboard_test.cc LIBS calica_validation calica_core ${OpenCV_LIBS})

# report.html and overlays. The fixture (a generated, realistic report.json)
# is shared by the structure test and the Chromium test.
add_library(calica_report_fixture STATIC report_fixture.cc)
target_link_libraries(calica_report_fixture PUBLIC calica_validation calica_core ${OpenCV_LIBS})
calica_add_test(validation report_html report_html_test.cc LIBS calica_report_fixture)
calica_add_test(validation overlay overlay_test.cc LIBS calica_validation calica_core ${OpenCV_LIBS})
calica_add_test(validation report_chromium report_chromium_test.cc LIBS calica_report_fixture LABELS report)
