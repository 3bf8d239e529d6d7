// CaLiCaNet weights as safetensors (internal; includes torch).
// Names are the module paths of named_parameters() and named_buffers()
// ("trunk.0.body.0.conv.weight", "...bn.running_mean"); float tensors F32,
// the BatchNorm step counters I64. __metadata__ keys:
//   format = "calica-net/1", calica_version, config_yaml (the full config),
//   normalisation = {"rgb_mean", "rgb_std", "depth": "range / max_depth_m", "max_depth_m"}.
#pragma once

#include <string>

#include "calica/net.h"
#include "calica/safetensors.h"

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
void LoadTensorsInto(CalicaNet& model, const SafeTensorsFile& file, const std::string& path,
                     bool depth_bn_from_shared = false);

}  // namespace calica::net
