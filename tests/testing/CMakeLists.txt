# Loopback helpers shared by tests and benchmarks that start servers: a free
# port, and a server binary run as a child process (no GoogleTest in them).
add_library(facetune_testing_net STATIC free_port.cc server_process.cc)
target_include_directories(facetune_testing_net PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_testing_net
  PUBLIC absl::status absl::statusor
  PRIVATE absl::strings facetune_warnings)
