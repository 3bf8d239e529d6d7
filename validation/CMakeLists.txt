# calica_validation: suites, simulation-in-the-loop runner, checkerboard baseline, reports, gate.
# Not built yet: see issue 6.
add_library(calica_validation INTERFACE)
target_link_libraries(calica_validation INTERFACE calica_core calica_net)
