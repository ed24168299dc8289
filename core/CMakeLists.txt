# core/: the library every binary links. No gRPC or Prometheus here.
# One small target per concept; each subdirectory owns its CMakeLists.txt.
add_subdirectory(util)
add_subdirectory(mesh)
add_subdirectory(render)
add_subdirectory(topology)
add_subdirectory(data)
add_subdirectory(eval)
