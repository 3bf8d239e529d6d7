# tests of app/ (ctest names app/...)
calica_add_test(app info info_test.cc LIBS calica_core LABELS badinput)
target_compile_definitions(test_app_info PRIVATE CALICA_EXE="$<TARGET_FILE:calica>"
  CALICA_TEST_HAVE_NET=$<BOOL:${CALICA_BUILD_NET}>)
add_dependencies(test_app_info calica)
# The CLI's reliability contract (thread bound, one-line errors, clean stderr).
calica_add_test(app cli cli_test.cc LIBS calica_core LABELS badinput)
target_compile_definitions(test_app_cli PRIVATE CALICA_EXE="$<TARGET_FILE:calica>"
  CALICA_TEST_HAVE_NET=$<BOOL:${CALICA_BUILD_NET}>)
add_dependencies(test_app_cli calica)
calica_add_test(app stderr stderr_test.cc LIBS calica_core)
target_compile_definitions(test_app_stderr PRIVATE CALICA_EXE="$<TARGET_FILE:calica>"
  CALICA_TEST_HAVE_NET=$<BOOL:${CALICA_BUILD_NET}>)
add_dependencies(test_app_stderr calica)
# The reviewed bad inputs: exit 2, one line, within 2 s and 500 MB.
calica_add_test(app bounded_input bounded_input_test.cc LIBS calica_core LABELS badinput)
target_compile_definitions(test_app_bounded_input PRIVATE CALICA_EXE="$<TARGET_FILE:calica>"
  CALICA_TEST_HAVE_NET=$<BOOL:${CALICA_BUILD_NET}>)
add_dependencies(test_app_bounded_input calica)
