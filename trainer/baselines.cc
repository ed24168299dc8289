#include "trainer/baselines.h"

#include <map>
#include <memory>

#include "core/eval/deformation_transfer.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {

TransferFn DeformationTransferFn(const Dataset& ds) {
  auto cache =
      std::make_shared<std::map<int, std::unique_ptr<DeformationTransfer>>>();
  return [&ds, cache](const TransferInputs& in) -> absl::StatusOr<Positions> {
    auto it = cache->find(in.content_subject);
    if (it == cache->end()) {
      ASSIGN_OR_RETURN(DeformationTransfer dt,
                       DeformationTransfer::Create(
                           Mesh{*in.content_neutral, ds.topology.triangles}));
      it = cache
               ->emplace(in.content_subject,
                         std::make_unique<DeformationTransfer>(std::move(dt)))
               .first;
    }
    return it->second->Transfer(*in.style_neutral, *in.style_face);
  };
}

}  // namespace facetune::trainer
