# Layering rules of BipedLab, enforced by the build (not by convention). Folders are layers:
#
#   app/    the two programs: bipedlab (desktop + headless commands), bipedlab-resident
#   ui/     the Qt widgets of the desktop app                          (bipedlab_ui)
#   jobs/   experiment pipeline, policy jobs, links, embedded robot, sweeps
#                                          (bipedlab_robot, bipedlab_jobs, bipedlab_sweep)
#   sim/ hw/ net/ rec/ db/   the simulator, the hardware drivers, the protocol, session logs,
#           the experiment database
#   learn/  networks, inverse-prediction policy, actor-critic, replay     (bipedlab_learning)
#   core/   robot description, kinematics, estimator, supervisor      (bipedlab_core)
#
# Three checks:
#  - link check at configure time: each layer target may link only its allowed libraries;
#  - include check at build time: a layer's sources may not include a forbidden library's headers
#    (Boost and MuJoCo headers live in /usr/include, so the link check alone would not catch them);
#  - the same include check for the project's own folders: a layer may include the headers of
#    the folders it USES (and its own), never those of another project folder.
set(BIPEDLAB_LAYERING_SCRIPT "${CMAKE_CURRENT_LIST_DIR}/check_includes.cmake")

# every folder of the project that holds a layer (bench/ and tests/ sit on top and may use all)
set(BIPEDLAB_FOLDERS core learn sim hw net rec db jobs ui app)

# forbidden include patterns per layer (extended regular expressions)
set(BIPEDLAB_FORBID_QT "<Q[A-Za-z]*>|<Qt[A-Za-z]*/|<qcustomplot|<qwt")
set(BIPEDLAB_FORBID_NET "<boost/asio|<asio|<sys/socket|<netinet/|<arpa/inet|<google/protobuf|<openssl/")
# the network without protobuf: for layers that use the wire messages but never a socket (rec/)
set(BIPEDLAB_FORBID_SOCKETS "<boost/asio|<asio|<sys/socket|<netinet/|<arpa/inet|<openssl/")
set(BIPEDLAB_FORBID_MUJOCO "<mujoco/")
set(BIPEDLAB_FORBID_DB "<sqlite3")
# Open MPI: only the sweep library (jobs/sweep.*, bipedlab_sweep) may include it; every layer
# forbids it (the jobs layer excludes jobs/sweep.* from that one rule)
set(BIPEDLAB_FORBID_MPI "<mpi\\.h>|<mpi/|<openmpi/|<mpi_")

# bipedlab_layer(target DIR dir USES folder... [USES_FILES path...] [FORBID regex...]
#                ALLOW lib... [MPI_EXCLUDE regex]): declare target as a layer of folder dir. It may
# include its own folder's headers, those of the USES folders and the exact USES_FILES (e.g. the
# generated net/bipedlab.pb.h), nothing else of the project; MPI_EXCLUDE: sources that may include
# Open MPI
function(bipedlab_layer target)
  cmake_parse_arguments(L "" "DIR;MPI_EXCLUDE" "FORBID;ALLOW;USES;USES_FILES" ${ARGN})
  set_property(GLOBAL APPEND PROPERTY BIPEDLAB_LAYERS ${target})
  set_property(TARGET ${target} PROPERTY BIPEDLAB_ALLOWED_LINKS "${L_ALLOW}")
  get_filename_component(own "${L_DIR}" NAME)
  set(others "")
  foreach(f IN LISTS BIPEDLAB_FOLDERS)
    if(NOT f STREQUAL own AND NOT f IN_LIST L_USES)
      list(APPEND others ${f})
    endif()
  endforeach()
  set(project_forbid "")
  if(others)
    list(JOIN others "|" alt)
    set(project_forbid "\"(${alt})/")
  endif()
  set(except "")
  foreach(p IN LISTS L_USES_FILES)
    string(REPLACE "." "\\." p "${p}")
    list(APPEND except "\"${p}\"")
  endforeach()
  list(JOIN except "|" except)
  if("${L_MPI_EXCLUDE}" STREQUAL "")
    bipedlab_include_check(${target} DIR "${L_DIR}"
      FORBID ${L_FORBID} ${project_forbid} ${BIPEDLAB_FORBID_MPI} EXCEPT "${except}")
  else()
    bipedlab_include_check(${target} DIR "${L_DIR}" FORBID ${L_FORBID} ${project_forbid}
      EXCEPT "${except}")
    bipedlab_include_check(${target}_mpi DIR "${L_DIR}" FORBID ${BIPEDLAB_FORBID_MPI}
      EXCLUDE "${L_MPI_EXCLUDE}" FOR ${target})
  endif()
endfunction()

# bipedlab_layer_also(target LAYER layer ALLOW lib...): a second library of a layer's folder:
# the same include rules (checked once, for the layer), its own allowed links
function(bipedlab_layer_also target)
  cmake_parse_arguments(L "" "LAYER" "ALLOW" ${ARGN})
  set_property(GLOBAL APPEND PROPERTY BIPEDLAB_LAYERS ${target})
  set_property(TARGET ${target} PROPERTY BIPEDLAB_ALLOWED_LINKS "${L_ALLOW}")
  add_dependencies(${target} ${L_LAYER}_layering)
endfunction()

# bipedlab_include_check(name DIR dir FORBID regex... [EXCLUDE regex] [EXCEPT regex] [FOR target]):
# building target (default: name) first checks that no source of dir (but those whose path
# matches EXCLUDE) includes a forbidden header (but those whose include matches EXCEPT)
function(bipedlab_include_check name)
  cmake_parse_arguments(L "" "DIR;EXCLUDE;EXCEPT;FOR" "FORBID" ${ARGN})
  if(NOT L_FOR)
    set(L_FOR ${name})
  endif()
  list(JOIN L_FORBID "|" forbid)
  if("${forbid}" STREQUAL "")
    return()  # nothing forbidden (an empty pattern would match every line)
  endif()
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS "${L_DIR}/*.h" "${L_DIR}/*.cc")
  set(stamp "${CMAKE_CURRENT_BINARY_DIR}/${name}.layering.stamp")
  add_custom_command(OUTPUT "${stamp}"
    COMMAND ${CMAKE_COMMAND} "-DDIR=${L_DIR}" "-DFORBID=${forbid}" "-DLAYER=${L_FOR}"
            "-DEXCLUDE=${L_EXCLUDE}" "-DEXCEPT=${L_EXCEPT}" -P "${BIPEDLAB_LAYERING_SCRIPT}"
    COMMAND ${CMAKE_COMMAND} -E touch "${stamp}"
    DEPENDS ${srcs} "${BIPEDLAB_LAYERING_SCRIPT}"
    COMMENT "layering: checking includes of ${name}" VERBATIM)
  add_custom_target(${name}_layering DEPENDS "${stamp}")
  add_dependencies(${L_FOR} ${name}_layering)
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
