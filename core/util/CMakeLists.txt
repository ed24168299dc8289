add_library(facetune_util compression.cc file.cc crc32.cc)
target_include_directories(facetune_util PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_util
  PUBLIC absl::status absl::statusor absl::strings
  PRIVATE ZLIB::ZLIB LibLZMA::LibLZMA facetune_warnings)
