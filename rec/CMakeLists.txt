# bipedlab_rec: session logs (crash-safe recording, reading back), replay through the estimator,
# CSV and MCAP exports. Plain C++17 + core + the wire protocol's protobuf messages + zlib +
# zstd (the MCAP chunks); no Qt, no sockets, no Boost.Asio, no MuJoCo.
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
add_library(bipedlab_rec STATIC
  export.cc
  export_mcap.cc
  foxglove_messages.cc
  mcap.cc
  mcap_check.cc
  mcap_zstd.cc
  proto_schema.cc
  replay.cc
  robot_frames.cc
  session_log.cc
  session_recorder.cc
  torso_pose.cc
)
target_link_libraries(bipedlab_rec PUBLIC bipedlab_core bipedlab_wire ZLIB::ZLIB Threads::Threads
                      PRIVATE PkgConfig::ZSTD)
bipedlab_warnings(bipedlab_rec)
bipedlab_layer(bipedlab_rec DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT} ${BIPEDLAB_FORBID_SOCKETS} ${BIPEDLAB_FORBID_MUJOCO}
         ${BIPEDLAB_FORBID_DB}
  USES core USES_FILES net/bipedlab.pb.h net/foxglove.pb.h
  ALLOW bipedlab_core bipedlab_wire ZLIB::ZLIB Threads::Threads PkgConfig::ZSTD)
