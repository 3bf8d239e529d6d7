# Geometric refinement of theta over a window of frames (torch-free, Ceres).
add_library(calica_refine refine.cc refine_frame.cc refine_intensity.cc refine_options.cc nearest_site.cc)
target_include_directories(calica_refine PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(calica_refine PUBLIC calica_core PRIVATE Ceres::ceres opencv_imgproc)
