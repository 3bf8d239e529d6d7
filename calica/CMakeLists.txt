# calica/: the calibration estimators, one library per part.
#   tracker/  calica_tracker  temporal filter + edge alignment (torch-free)
#   refine/   calica_refine   geometric refinement over a window (torch-free, Ceres)
#   net/      calica_net      CaLiCaNet (libtorch PRIVATE) and, here, calibrate.cc:
#                             the `calica calibrate` pipeline (net, then refinement)
# Public headers of calica_net (config.h, safetensors.h, train.h, predictor.h,
# ../calibrate.h) are torch-free; net.h, weights.h and data.h are internal and
# include torch.
add_subdirectory(tracker)
add_subdirectory(refine)
add_subdirectory(net)
