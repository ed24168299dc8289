# core/eval: see the headers in this directory.

# Deformation transfer (Sumner & Popovic 2004), the paper's baseline.
add_library(facetune_deformation_transfer deformation_transfer.cc)
target_include_directories(facetune_deformation_transfer
  PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_deformation_transfer
  PUBLIC facetune_mesh Eigen3::Eigen absl::status absl::statusor
  PRIVATE absl::strings facetune_warnings)
