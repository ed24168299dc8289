# core/model: model bundles (bundle.h; protobuf only, no gRPC, no libtorch)
# and FaceModel, the inference API over a bundle (face_model.h; libtorch).
#
# bundle.proto is compiled by protoc at build time into the build tree only
# (${CMAKE_CURRENT_BINARY_DIR}/gen/core/model/bundle.pb.h, included as
# "core/model/bundle.pb.h"). The generated header is private to
# facetune_bundle; tests that craft payloads link facetune_bundle_proto.
set(_gen_dir "${CMAKE_CURRENT_BINARY_DIR}/gen")
set(_gen_src "${_gen_dir}/core/model/bundle.pb.cc")
set(_gen_hdr "${_gen_dir}/core/model/bundle.pb.h")
add_custom_command(
  OUTPUT "${_gen_src}" "${_gen_hdr}"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${_gen_dir}"
  COMMAND protobuf::protoc
    --proto_path=${PROJECT_SOURCE_DIR}
    --cpp_out=${_gen_dir}
    core/model/bundle.proto
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bundle.proto" protobuf::protoc
  COMMENT "protoc: core/model/bundle.proto"
  VERBATIM)

add_library(facetune_bundle_proto STATIC "${_gen_src}" "${_gen_hdr}")
# Generated code is not ours to lint: no facetune_warnings, SYSTEM include.
target_include_directories(facetune_bundle_proto SYSTEM PUBLIC "${_gen_dir}")
target_link_libraries(facetune_bundle_proto PUBLIC protobuf::libprotobuf)
set_target_properties(facetune_bundle_proto PROPERTIES
  POSITION_INDEPENDENT_CODE ON)

add_library(facetune_bundle bundle.cc)
target_include_directories(facetune_bundle PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_bundle
  PUBLIC facetune_mesh absl::status absl::statusor
  PRIVATE facetune_bundle_proto facetune_util absl::strings ZLIB::ZLIB
    facetune_warnings)

add_library(facetune_model face_model.cc generator_loading.cc model_tensors.cc
  request_checks.cc architecture.cc weight_precision.cc)
target_include_directories(facetune_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_model
  PUBLIC facetune_bundle facetune_mesh absl::status absl::statusor
  PRIVATE facetune_nn facetune_topology absl::strings facetune_warnings)

# One performance retargeted onto one avatar (retarget_session.h): the state
# of a Retarget stream, with its 1-euro smoothing.
add_library(facetune_retarget retarget_session.cc one_euro_filter.cc)
target_include_directories(facetune_retarget PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facetune_retarget
  PUBLIC facetune_model facetune_mesh absl::statusor
  PRIVATE facetune_nn facetune_data absl::strings facetune_warnings)
