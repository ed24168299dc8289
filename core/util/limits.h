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

}  // namespace facetune

#endif  // FACETUNE_CORE_UTIL_LIMITS_H_
