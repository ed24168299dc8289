// `facetune rig FACE OUT.glb` and `facetune models --template T.glb`: rigs
// and the template as binary glTF, which the server writes
// (GenerateRigRequest.glb, GetModelRequest.template_glb). A rig's .glb has
// the rig's neutral shape as the base
// (GenerateRig's reconstruction of the face, so that every target shares its
// error), one morph target per other shape, positions in metres.
#ifndef FACETUNE_CLIENT_RIG_GLB_H_
#define FACETUNE_CLIENT_RIG_GLB_H_

#include <string>

#include "absl/status/status.h"
#include "client/commands.h"
#include "facetune/v1/facetune.pb.h"

namespace facetune::client {

// True for an output path ending in .glb (any case).
bool IsGlbPath(const std::string& path);

// GenerateRigRequest.glb from `command`'s names ("model" or "arkit";
// InvalidArgument otherwise) and quantization: the server writes the .glb
// (core/data/rig_export.h).
absl::Status SetGlbOptions(const RigCommand& command, v1::GlbOptions* glb);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_RIG_GLB_H_
