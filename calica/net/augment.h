// Camera realism for training samples (train.camera_realism): what a real
// camera does to an image that the renderer does not (internal; torch).
//
// Applied to a sample's RGB input in [0, 1] grey units inside its valid
// area, training only, every draw a function of the label's key (so
// --resume repeats it). In order, as light passes a camera:
//   blur       Gaussian, sigma uniform in [0, blur_px] net pixels (defocus,
//              motion and the demosaicing's low-pass);
//   vignetting gain 1 - v * r^2, v uniform in [0, vignetting], r the distance
//              from the image centre over the half diagonal;
//   response   gamma: I^gamma, ln gamma uniform in +-gamma (exposure and tone
//              curve);
//   colour     a gain per channel uniform in [1 - colour, 1 + colour] (white
//              balance, a sensor's colour statistics);
//   noise      Gaussian per pixel and channel, sigma uniform in [0, noise]
//              (shot and read noise at the net's resolution);
// then clamped to [0, 1]. All zero = identity (the shipped model). Only a
// share `fraction` of the labels (drawn from the key) get it; the others
// keep the render as it is, so the net also sees the clean domain.
#pragma once

#include <cstdint>

#include "calica/net/config.h"
#include "calica/net/net.h"

namespace calica::net {

// rgb: [3, H, W] normalised ((I - kRgbMean) / kRgbStd, 0 outside valid);
// valid: [1, H, W] 0 / 1. Returns the augmented rgb, normalised alike.
torch::Tensor ApplyCameraRealism(const torch::Tensor& rgb, const torch::Tensor& valid, const NetCameraRealismConfig& c,
                                 uint64_t key);

}  // namespace calica::net
