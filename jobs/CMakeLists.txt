# jobs: what the programs and the desktop app run on a robot, without Qt — the control links and
# their decorators, the embedded simulated robot, the inverse-prediction policy's jobs, the
# experiment pipeline and its database store, and the sweeps on Open MPI. Plots are injected
# (PlotWriter): the Qt renderer lives in ui/, the programs in app/ hand it down.

# the embedded robot and the links to a robot: what the server tests need (and build again under
# the sanitizers), without the learning jobs
add_library(bipedlab_robot STATIC embedded_robot.cc probe.cc control_link.cc stoppable_link.cc
            operated_link.cc operator.cc)
target_link_libraries(bipedlab_robot PUBLIC bipedlab_core bipedlab_sim bipedlab_net)
bipedlab_warnings(bipedlab_robot)

# the learning pipeline's jobs: record/fit/walk, the experiment, its outputs and its database
add_library(bipedlab_jobs STATIC
  experiment.cc
  experiment_config.cc
  robot_variation.cc
  experiment_run.cc
  experiment_output.cc
  evaluate.cc
  experiment_store.cc
  finalists.cc
  checkpoint_writer.cc
  learned_policy.cc
  open_robot.cc
  policy_jobs.cc
  recording_link.cc
  identify.cc
  identify_log.cc
  identify_params.cc
  identify_replay.cc
  identify_routine.cc
  identify_recording.cc
  identify_output.cc
)
target_link_libraries(bipedlab_jobs PUBLIC bipedlab_robot bipedlab_learning bipedlab_core
                      bipedlab_sim bipedlab_net bipedlab_rec bipedlab_db)
bipedlab_warnings(bipedlab_jobs)

# the sweep command on Open MPI (docs/sweep.md): the only code that includes <mpi.h> (its
# headers are private to this library; the include check keeps them out of the others)
enable_language(C)  # FindMPI checks the C compiler wrapper
find_package(MPI REQUIRED COMPONENTS C)
add_library(bipedlab_sweep STATIC sweep.cc)
target_link_libraries(bipedlab_sweep PUBLIC bipedlab_jobs PRIVATE MPI::MPI_C)
# the C API from C++: without these mpi.h pulls in the deprecated C++ bindings
target_compile_definitions(bipedlab_sweep PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
bipedlab_warnings(bipedlab_sweep)

set(jobs_allow bipedlab_core bipedlab_learning bipedlab_sim bipedlab_net bipedlab_rec bipedlab_db)
bipedlab_layer(bipedlab_jobs DIR ${CMAKE_CURRENT_SOURCE_DIR}
  FORBID ${BIPEDLAB_FORBID_QT}
  USES core learn sim net rec db
  ALLOW bipedlab_robot ${jobs_allow}
  MPI_EXCLUDE "/jobs/sweep\\.(h|cc)$")
bipedlab_layer_also(bipedlab_robot LAYER bipedlab_jobs ALLOW bipedlab_core bipedlab_sim bipedlab_net)
bipedlab_layer_also(bipedlab_sweep LAYER bipedlab_jobs ALLOW bipedlab_jobs MPI::MPI_C)
