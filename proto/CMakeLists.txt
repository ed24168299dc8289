# facetune_proto: C++ messages and gRPC stubs for proto/facetune/v1/*.proto.
# Generated into the build tree only (${CMAKE_CURRENT_BINARY_DIR}/facetune/v1/),
# included as "facetune/v1/facetune.pb.h" and "facetune/v1/facetune.grpc.pb.h".
#
# One add_custom_command runs protoc once with both generators. CMake 3.25's
# protobuf_generate() can drive grpc_cpp_plugin (LANGUAGE grpc, PLUGIN
# protoc-gen-grpc=...), but needs two calls and does not make the outputs
# depend on the plugin binary; this is shorter and rebuilds when either tool
# changes.
set(_proto_dir "${CMAKE_CURRENT_SOURCE_DIR}")
set(_gen_dir "${CMAKE_CURRENT_BINARY_DIR}")
set(_protos facetune/v1/facetune.proto)

set(_gen_srcs)
set(_gen_hdrs)
foreach(_proto IN LISTS _protos)
  string(REGEX REPLACE "\\.proto$" "" _stem "${_proto}")
  list(APPEND _gen_srcs "${_gen_dir}/${_stem}.pb.cc" "${_gen_dir}/${_stem}.grpc.pb.cc")
  list(APPEND _gen_hdrs "${_gen_dir}/${_stem}.pb.h" "${_gen_dir}/${_stem}.grpc.pb.h")
  list(APPEND _abs_protos "${_proto_dir}/${_proto}")
endforeach()

add_custom_command(
  OUTPUT ${_gen_srcs} ${_gen_hdrs}
  COMMAND protobuf::protoc
    --proto_path=${_proto_dir}
    --cpp_out=${_gen_dir}
    --grpc_out=${_gen_dir}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    ${_protos}
  WORKING_DIRECTORY "${_proto_dir}"
  DEPENDS ${_abs_protos} protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "protoc + grpc_cpp_plugin: ${_protos}"
  VERBATIM)

add_library(facetune_proto STATIC ${_gen_srcs} ${_gen_hdrs})
# Generated code is not ours to lint: no facetune_warnings, and the include
# directory is SYSTEM so that its warnings do not reach our targets.
target_include_directories(facetune_proto SYSTEM PUBLIC "${_gen_dir}")
target_link_libraries(facetune_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set_target_properties(facetune_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
