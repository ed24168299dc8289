#include "core/mesh/obj_uvs.h"

#include "core/mesh/obj_reader.h"
#include "core/util/status_macros.h"

namespace facetune {

absl::StatusOr<CornerUvs> ReadObjCornerUvs(absl::string_view obj,
                                           const std::string& name) {
  CornerUvs uvs;
  RETURN_IF_ERROR(ParseObj(obj, name, &uvs).status());
  return uvs;
}

}  // namespace facetune
