// CaLiCaNet weights as safetensors (internal; includes torch).
// Names are the module paths of named_parameters() and named_buffers()
// ("trunk.0.body.0.conv.weight", "...bn.running_mean"); float tensors F32,
// the BatchNorm step counters I64. __metadata__ keys:
//   format = "calica-net/1", calica_version, config_yaml (the full config),
//   normalisation = {"rgb_mean", "rgb_std", "depth": "range / max_depth_m", "max_depth_m"}.
#pragma once

#include <string>
#include <vector>

#include "calica/net/net.h"
#include "calica/net/safetensors.h"

namespace calica::net {

inline constexpr const char* kWeightsFormat = "calica-net/1";

SafeTensorsFile ModelToSafeTensors(CalicaNet& model);
void SaveModel(const std::string& path, CalicaNet& model);  // atomic
// Builds the model from the file's config and loads every tensor. Throws
// InputError naming the file for a corrupt file, a missing/extra/mis-shaped/
// mis-typed tensor or a bad embedded config.
CalicaNet LoadModel(const std::string& path);
// Loads `file` into an existing model with the same checks. With
// depth_bn_from_shared, a model with model.modality_bn takes the depth
// BatchNorms ("...bn_depth...") it misses in the file from the shared ones
// ("...bn..."): a file written before the switch starts a fine-tune or a
// BatchNorm re-estimation (calica train --init, --recalibrate-bn).
//
// With grow, the model may be a larger architecture than the file's (a
// switch such as model.corr_fine turned on): a tensor the file lacks keeps
// the model's initialisation, and a convolution or linear weight that has
// more input channels than the file's (dimension 1, all else equal) takes
// the file's weights in its first channels and 0 in the rest. New inputs are
// appended after the old ones (model.cc), so the grown net computes the
// file's function until training moves the new weights ("function-preserving
// growth"). Returns the names of the tensors that were grown or kept new.
std::vector<std::string> LoadTensorsInto(CalicaNet& model, const SafeTensorsFile& file, const std::string& path,
                                         bool depth_bn_from_shared = false, bool grow = false);

}  // namespace calica::net
