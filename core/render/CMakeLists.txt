# core/render: software rasterizer, PNG codec, colour maps, bitmap text and
# contact sheets (see the headers in this directory).
add_library(facetune_render
  image.cc
  png.cc
  text.cc
  colormap.cc
  rasterizer.cc
  contact_sheet.cc)
target_include_directories(facetune_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_render
  PUBLIC facetune_mesh absl::status absl::statusor absl::strings
  PRIVATE facetune_util ZLIB::ZLIB facetune_warnings)
