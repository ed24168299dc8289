// Size limits that the server and its clients agree on.
#ifndef FACETUNE_CORE_UTIL_LIMITS_H_
#define FACETUNE_CORE_UTIL_LIMITS_H_

namespace facetune {

// The largest encoded mesh one gRPC message carries, bytes (64 MiB). The
// server's and the client's message limits are this plus room for the rest
// of the message.
inline constexpr int kMaxMeshBytes = 64 << 20;
// The largest gRPC message either end accepts: one mesh at the limit and the
// rest of the message (codes, options; 1 MiB).
inline constexpr int kMaxMessageBytes = kMaxMeshBytes + (1 << 20);
// The most faces one request runs through the model at once: its batch
// (Encode's meshes, Decode's codes, Transfer's contents, Neutralize's meshes,
// Interpolate's t, GenerateRig's shapes). The network's working memory grows
// with the batch, about 7.4 MiB per face of the ICT template (6,706
// vertices; server/README.md, "Memory"), so a 64 MiB message of ~2,000 faces
// would need ~15 GiB at once; 32 faces need ~240 MiB. Split larger batches
// into several calls.
inline constexpr int kMaxBatchFaces = 32;
// The most shapes one GenerateRig call returns (names may repeat); the model
// decodes them kMaxBatchFaces at a time. ARKit's rig has 52.
inline constexpr int kMaxRigShapes = 256;

}  // namespace facetune

#endif  // FACETUNE_CORE_UTIL_LIMITS_H_
