# core/: the library every binary links. No gRPC or Prometheus here.
# One small target per concept; each subdirectory owns its CMakeLists.txt.
add_subdirectory(util)
add_subdirectory(mesh)
add_subdirectory(render)
add_subdirectory(topology)
add_subdirectory(data)
add_subdirectory(eval)
add_subdirectory(nn)

# Evaluation protocol and baselines (metrics, offset copy, reports).
add_library(facetune_eval eval/metrics.cc eval/report.cc eval/rig_metrics.cc
  eval/stream_metrics.cc)
target_include_directories(facetune_eval PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_eval
  PUBLIC facetune_data facetune_mesh
  PRIVATE nlohmann_json::nlohmann_json facetune_warnings)
add_subdirectory(model)
