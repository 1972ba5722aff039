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

# bipedlab: the desktop application (ui/, Qt5) and its headless jobs (no display needed)
add_executable(bipedlab bipedlab_main.cc ip_commands.cc rec_commands.cc)
target_link_libraries(bipedlab PRIVATE bipedlab_app bipedlab_ui)
bipedlab_warnings(bipedlab)
