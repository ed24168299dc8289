// `facetune register HEAD OUT`: a user's head or face mesh of any topology
// registered to the model's template (the Register RPC): OUT is the
// registered face (template topology, any mesh format), and with --report
// a JSON file holds the similarity to the user's frame, the residuals and
// each user vertex's template triangle, barycentric weights and distance.
#ifndef FACETUNE_CLIENT_REGISTER_H_
#define FACETUNE_CLIENT_REGISTER_H_

#include <ostream>
#include <string>

#include "absl/status/status.h"
#include "client/commands.h"
#include "client/rpc_client.h"

namespace facetune::client {

struct RegisterCommand {
  ModelSelection model;
  std::string head;       // any mesh file
  std::string output;     // the registered face
  std::string landmarks;  // optional: 68 lines "x y z" (nan: unknown)
  std::string report;     // optional JSON
};

absl::Status RunRegister(FaceTuneClient& client, const RegisterCommand& c,
                         std::ostream& out);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_REGISTER_H_
