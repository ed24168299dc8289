add_library(facetune_data arkit_names.cc dataset.cc face_registration.cc
  user_mesh.cc user_head_benchmark.cc
  ict_geometry.cc ict_law_b.cc
  ict_synth.cc
  ict_synth_metadata.cc
  performance.cc
  scan_noise.cc)

# Rigs as glTF for platforms (rig_export.h), shared by server and client.
add_library(facetune_rig_export rig_export.cc)
target_include_directories(facetune_rig_export PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_rig_export
  PUBLIC facetune_mesh absl::statusor
  PRIVATE facetune_data facetune_gltf facetune_warnings)
target_include_directories(facetune_data PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_data
  PUBLIC facetune_mesh facetune_topology Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json facetune_warnings)
