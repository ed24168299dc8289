add_library(facetune_data dataset.cc)
target_include_directories(facetune_data PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_data
  PUBLIC facetune_mesh Threads::Threads
  PRIVATE facetune_warnings)
