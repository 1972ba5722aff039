# bipedlab-resident: the program on the robot (core + sim backend + net; no Qt)
add_executable(bipedlab-resident resident_main.cc)
target_link_libraries(bipedlab-resident PRIVATE bipedlab_core bipedlab_sim bipedlab_net)
target_link_libraries(bipedlab-resident PRIVATE bipedlab_hw)  # --backend dynamixel
bipedlab_warnings(bipedlab-resident)

# the app's pieces that do not need Qt (embedded robot, headless jobs), shared with tests
# the embedded robot and the links to a robot: what the server tests need (and build again under
# the sanitizers), without the learning jobs
add_library(bipedlab_robot STATIC embedded_robot.cc probe.cc control_link.cc)
target_link_libraries(bipedlab_robot PUBLIC bipedlab_core bipedlab_sim bipedlab_net)
bipedlab_warnings(bipedlab_robot)
add_library(bipedlab_app STATIC ip_jobs.cc experiment.cc experiment_output.cc learned_policy.cc)
target_link_libraries(bipedlab_app PUBLIC bipedlab_robot bipedlab_learning bipedlab_core bipedlab_sim
                      bipedlab_net bipedlab_rec)
# the session recorder's ControlLink (rec/, docs/session-log.md)
target_sources(bipedlab_app PRIVATE recording_link.cc)
# the experiment database of a run and its resume (db/, docs/experiment-db.md)
target_sources(bipedlab_app PRIVATE experiment_store.cc)
target_link_libraries(bipedlab_app PUBLIC bipedlab_db)
bipedlab_warnings(bipedlab_app)

# the sweep command on Open MPI (docs/sweep.md): the only code that includes <mpi.h> (its
# headers are private to this library; the include check below keeps them out of app/'s others)
enable_language(C)  # FindMPI checks the C compiler wrapper
find_package(MPI REQUIRED COMPONENTS C)
add_library(bipedlab_sweep STATIC sweep.cc)
target_link_libraries(bipedlab_sweep PUBLIC bipedlab_app PRIVATE bipedlab_ui MPI::MPI_C)
# the C API from C++: without these mpi.h pulls in the deprecated C++ bindings
target_compile_definitions(bipedlab_sweep PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
bipedlab_warnings(bipedlab_sweep)
bipedlab_include_check(bipedlab_app DIR ${CMAKE_CURRENT_SOURCE_DIR} FORBID ${BIPEDLAB_FORBID_MPI}
  EXCLUDE "/app/sweep\\.(h|cc)$")

# bipedlab: the desktop application (ui/, Qt5) and its headless jobs (no display needed)
add_executable(bipedlab bipedlab_main.cc ip_commands.cc rec_commands.cc)
target_link_libraries(bipedlab PRIVATE bipedlab_app bipedlab_ui bipedlab_sweep)
bipedlab_warnings(bipedlab)
