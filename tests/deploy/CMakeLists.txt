# deploy/ recipes (Slurm scripts, Kubernetes manifests) run with local
# processes; they drive calica validate and train, which exist only with the net.
if(CALICA_BUILD_NET)
  calica_add_test(deploy recipes recipes_test.cc LIBS yaml-cpp nlohmann_json::nlohmann_json)
  target_compile_definitions(test_deploy_recipes PRIVATE CALICA_EXE="$<TARGET_FILE:calica>"
                             CALICA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_include_directories(test_deploy_recipes PRIVATE ${CMAKE_SOURCE_DIR})
  add_dependencies(test_deploy_recipes calica)
endif()
