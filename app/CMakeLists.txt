add_executable(calica main.cc)
target_link_libraries(calica PRIVATE calica_core CLI11::CLI11)
