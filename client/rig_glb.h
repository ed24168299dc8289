// `facetune rig FACE OUT.glb`: a GenerateRig response as one binary glTF
// (core/mesh/gltf_rig.h): the rig's neutral shape as the base (GenerateRig's
// reconstruction of the face, so that every target shares its error), one
// morph target per other shape, positions in metres.
#ifndef FACETUNE_CLIENT_RIG_GLB_H_
#define FACETUNE_CLIENT_RIG_GLB_H_

#include <string>

#include "absl/status/status.h"
#include "client/commands.h"
#include "client/rpc_client.h"
#include "facetune/v1/facetune.pb.h"

namespace facetune::client {

// True for an output path ending in .glb (any case).
bool IsGlbPath(const std::string& path);

// Writes `response` to command.output_dir as a .glb, atomically, with
// `triangles` (the input face's; empty: the template's), the names and
// quantization of `command`. FailedPrecondition without a "neutral" shape;
// InvalidArgument for names "arkit" when the model lacks one of ICT's 53
// shapes (the message lists them).
absl::Status WriteRigGlb(FaceTuneClient& client,
                         const v1::GenerateRigResponse& response,
                         const Triangles& triangles, const RigCommand& command);

// Writes `template_mesh` (mm) as a .glb without morph targets, in template
// vertex order with positions in metres, atomically: what stock glTF
// loaders read in the model's own order (GetModel's Draco template reaches
// them in edgebreaker order without facetune's index attribute).
absl::Status WriteTemplateGlb(const std::string& path,
                              const Mesh& template_mesh);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_RIG_GLB_H_
