// Bearer-token authentication for facetune.v1.FaceTune: a call must carry
// the metadata "authorization: Bearer <token>" (scheme case-insensitive,
// RFC 6750) with the configured token, compared in constant time.
//
// The check runs in FaceTuneService's admission, before the in-flight limit
// (FaceTuneServiceOptions::bearer_token), so grpc.health.v1 and reflection,
// other services, stay open. Not a grpc::AuthMetadataProcessor: gRPC
// accepts one only on secure (TLS) server credentials (insecure ones abort
// on SetAuthMetadataProcessor), and it would see health and reflection too;
// not an interceptor: gRPC's server interceptors cannot fail a call.
#ifndef FACETUNE_SERVER_AUTH_H_
#define FACETUNE_SERVER_AUTH_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace facetune::server {

// a == b in time that depends on the lengths only, not on the contents.
bool ConstantTimeEquals(absl::string_view a, absl::string_view b);

// OK when `authorization` (the metadata value; empty when absent) is
// "Bearer <expected>"; Unauthenticated otherwise, with a message that never
// contains either token.
absl::Status CheckBearerToken(absl::string_view authorization,
                              absl::string_view expected);

// The token for --auth-token-file / FACETUNE_AUTH_TOKEN: the file's
// contents without surrounding whitespace when `file` is set, else `env`
// (the variable's value, null when unset) likewise trimmed, else "" (no
// auth). InvalidArgument when both are set, when the file cannot be read or
// the token is empty or holds whitespace or control characters.
absl::StatusOr<std::string> LoadBearerToken(const std::string& file,
                                            const char* env);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_AUTH_H_
