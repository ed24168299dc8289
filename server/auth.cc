#include "server/auth.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace facetune::server {
namespace {

constexpr absl::string_view kScheme = "bearer ";

absl::StatusOr<std::string> Validated(absl::string_view raw,
                                      absl::string_view source) {
  const absl::string_view token = absl::StripAsciiWhitespace(raw);
  if (token.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source, " holds an empty token"));
  }
  for (const char c : token) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u == 0x7f) {
      return absl::InvalidArgumentError(absl::StrCat(
          source, ": the token holds whitespace or control characters"));
    }
  }
  return std::string(token);
}

}  // namespace

bool ConstantTimeEquals(absl::string_view a, absl::string_view b) {
  const size_t n = std::max(a.size(), b.size());
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? a[i] : 0;
    const unsigned char y = i < b.size() ? b[i] : 0;
    diff |= x ^ y;
  }
  return diff == 0;
}

absl::Status CheckBearerToken(absl::string_view authorization,
                              absl::string_view expected) {
  if (authorization.empty()) {
    return absl::UnauthenticatedError(
        "missing credentials: send the metadata 'authorization: Bearer "
        "<token>'");
  }
  if (authorization.size() < kScheme.size() ||
      !absl::EqualsIgnoreCase(authorization.substr(0, kScheme.size()),
                              kScheme)) {
    return absl::UnauthenticatedError(
        "the authorization metadata is not 'Bearer <token>'");
  }
  const absl::string_view token =
      absl::StripAsciiWhitespace(authorization.substr(kScheme.size()));
  if (!ConstantTimeEquals(token, expected)) {
    return absl::UnauthenticatedError("invalid bearer token");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> LoadBearerToken(const std::string& file,
                                            const char* env) {
  const bool have_env = env != nullptr && *env != '\0';
  if (!file.empty() && have_env) {
    return absl::InvalidArgumentError(
        "both --auth-token-file (FACETUNE_AUTH_TOKEN_FILE) and "
        "FACETUNE_AUTH_TOKEN are set; set one");
  }
  if (!file.empty()) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
      return absl::InvalidArgumentError(
          absl::StrCat("cannot read the auth token file ", file));
    }
    std::ostringstream bytes;
    bytes << in.rdbuf();
    return Validated(bytes.str(), absl::StrCat("the auth token file ", file));
  }
  if (have_env) return Validated(env, "FACETUNE_AUTH_TOKEN");
  return std::string();
}

}  // namespace facetune::server
