# tests of app/ (ctest names app/...). Each runs the calica binary:
# CALICA_EXE is its path, CALICA_TEST_HAVE_NET says whether it has the net.
function(calica_add_app_test name source)
  calica_add_test(app ${name} ${source} LIBS calica_core ${ARGN})
  target_compile_definitions(test_app_${name} PRIVATE CALICA_EXE="$<TARGET_FILE:calica>"
    CALICA_TEST_HAVE_NET=$<BOOL:${CALICA_BUILD_NET}>)
  add_dependencies(test_app_${name} calica)
endfunction()

calica_add_app_test(info info_test.cc LABELS badinput)
# The CLI's reliability contract (thread bound, one-line errors, clean stderr).
calica_add_app_test(cli cli_test.cc LABELS badinput)
calica_add_app_test(stderr stderr_test.cc)
# The reviewed bad inputs: exit 2, one line, within 2 s and 500 MB.
calica_add_app_test(bounded_input bounded_input_test.cc LABELS badinput)
