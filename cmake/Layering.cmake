# Layering rules of BipedLab, enforced by the build (not by convention):
#  - link check at configure time: each layer target may link only its allowed libraries;
#  - include check at build time: a layer's sources may not include a forbidden library's headers
#    (Boost and MuJoCo headers live in /usr/include, so the link check alone would not catch them).
set(BIPEDLAB_LAYERING_SCRIPT "${CMAKE_CURRENT_LIST_DIR}/check_includes.cmake")

# forbidden include patterns per layer (extended regular expressions)
set(BIPEDLAB_FORBID_QT "<Q[A-Za-z]*>|<Qt[A-Za-z]*/|<qcustomplot|<qwt")
set(BIPEDLAB_FORBID_NET "<boost/asio|<asio|<sys/socket|<netinet/|<arpa/inet|<google/protobuf|<openssl/")
# the network without protobuf: for layers that use the wire messages but never a socket (rec/)
set(BIPEDLAB_FORBID_SOCKETS "<boost/asio|<asio|<sys/socket|<netinet/|<arpa/inet|<openssl/")
set(BIPEDLAB_FORBID_MUJOCO "<mujoco/")
set(BIPEDLAB_FORBID_DB "<sqlite3")
# Open MPI: only the sweep library (app/sweep.*, bipedlab_sweep) may include it; every layer
# forbids it, and bipedlab_include_check forbids it in app/'s other sources
set(BIPEDLAB_FORBID_MPI "<mpi\\.h>|<mpi/|<openmpi/|<mpi_")

# bipedlab_layer(target DIR dir FORBID regex ALLOW lib...): declare target as a layer
function(bipedlab_layer target)
  cmake_parse_arguments(L "" "DIR" "FORBID;ALLOW" ${ARGN})
  set_property(GLOBAL APPEND PROPERTY BIPEDLAB_LAYERS ${target})
  set_property(TARGET ${target} PROPERTY BIPEDLAB_ALLOWED_LINKS "${L_ALLOW}")
  bipedlab_include_check(${target} DIR "${L_DIR}" FORBID ${L_FORBID} ${BIPEDLAB_FORBID_MPI})
endfunction()

# bipedlab_include_check(target DIR dir FORBID regex... [EXCLUDE regex]): building target first
# checks that no source of dir (but those whose path matches EXCLUDE) includes a forbidden header
function(bipedlab_include_check target)
  cmake_parse_arguments(L "" "DIR;EXCLUDE" "FORBID" ${ARGN})
  list(JOIN L_FORBID "|" forbid)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS "${L_DIR}/*.h" "${L_DIR}/*.cc")
  set(stamp "${CMAKE_CURRENT_BINARY_DIR}/${target}.layering.stamp")
  add_custom_command(OUTPUT "${stamp}"
    COMMAND ${CMAKE_COMMAND} "-DDIR=${L_DIR}" "-DFORBID=${forbid}" "-DLAYER=${target}"
            "-DEXCLUDE=${L_EXCLUDE}" -P "${BIPEDLAB_LAYERING_SCRIPT}"
    COMMAND ${CMAKE_COMMAND} -E touch "${stamp}"
    DEPENDS ${srcs} "${BIPEDLAB_LAYERING_SCRIPT}"
    COMMENT "layering: checking includes of ${target}" VERBATIM)
  add_custom_target(${target}_layering DEPENDS "${stamp}")
  add_dependencies(${target} ${target}_layering)
endfunction()

# at the end of configuration: every layer links only what it is allowed to
function(bipedlab_check_layering)
  get_property(layers GLOBAL PROPERTY BIPEDLAB_LAYERS)
  foreach(t IN LISTS layers)
    get_target_property(allowed ${t} BIPEDLAB_ALLOWED_LINKS)
    get_target_property(links ${t} LINK_LIBRARIES)
    if(NOT links)
      continue()
    endif()
    foreach(l IN LISTS links)
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" l "${l}")
      if(NOT l IN_LIST allowed)
        message(FATAL_ERROR "layering: ${t} links '${l}', which is not allowed for this layer "
                            "(allowed: ${allowed})")
      endif()
    endforeach()
  endforeach()
endfunction()
