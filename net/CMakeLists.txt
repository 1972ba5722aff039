# bipedlab_net: wire protocol, server and client (core + Boost.Asio + protobuf + OpenSSL; no Qt)
find_package(Protobuf REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(OpenSSL REQUIRED)

# protobuf code generated from the schema (C++ for the project, Python for examples/)
set(GEN_DIR ${CMAKE_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${GEN_DIR}/net ${CMAKE_BINARY_DIR}/python)
add_custom_command(
  OUTPUT ${GEN_DIR}/net/bipedlab.pb.cc ${GEN_DIR}/net/bipedlab.pb.h
         ${CMAKE_BINARY_DIR}/python/bipedlab_pb2.py
  COMMAND protobuf::protoc --cpp_out=${GEN_DIR}/net --python_out=${CMAKE_BINARY_DIR}/python
          -I ${CMAKE_CURRENT_SOURCE_DIR}/proto ${CMAKE_CURRENT_SOURCE_DIR}/proto/bipedlab.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proto/bipedlab.proto
  COMMENT "protoc: bipedlab.proto" VERBATIM)
# the Foxglove visualization messages of the MCAP export (rec/), in the same library
add_custom_command(
  OUTPUT ${GEN_DIR}/net/foxglove.pb.cc ${GEN_DIR}/net/foxglove.pb.h
  COMMAND protobuf::protoc --cpp_out=${GEN_DIR}/net
          -I ${CMAKE_CURRENT_SOURCE_DIR}/proto ${CMAKE_CURRENT_SOURCE_DIR}/proto/foxglove.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proto/foxglove.proto
  COMMENT "protoc: foxglove.proto" VERBATIM)
add_library(bipedlab_wire STATIC ${GEN_DIR}/net/bipedlab.pb.cc ${GEN_DIR}/net/foxglove.pb.cc)
target_include_directories(bipedlab_wire SYSTEM PUBLIC ${GEN_DIR})
target_link_libraries(bipedlab_wire PUBLIC protobuf::libprotobuf)
set_target_properties(bipedlab_wire PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(bipedlab_net STATIC
  auth.cc
  client.cc
  command_messages.cc
  convert.cc
  foxglove_server.cc
  frame.cc
  lockstep_client.cc
  server.cc
  tls.cc
  transport.cc
)
target_link_libraries(bipedlab_net PUBLIC bipedlab_core bipedlab_wire Boost::boost
                      OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
bipedlab_warnings(bipedlab_net)
bipedlab_layer(bipedlab_net DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_MUJOCO} ${BIPEDLAB_FORBID_DB}
  USES core
  ALLOW bipedlab_core bipedlab_wire Boost::boost OpenSSL::SSL OpenSSL::Crypto Threads::Threads)
# the generated wire messages: a library of the net layer that links only protobuf
bipedlab_layer_also(bipedlab_wire LAYER bipedlab_net ALLOW protobuf::libprotobuf)
