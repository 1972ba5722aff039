# app: the two programs — their mains and their command parsing, nothing else (the jobs they run
# are in jobs/, the widgets in ui/)

# bipedlab-resident: the program on the robot (core + sim backend + hw + net + rec's Foxglove
# messages for --foxglove; no Qt)
add_executable(bipedlab-resident resident_main.cc resident_serving.cc foxglove_feed.cc
               operator_hands.cc)
target_link_libraries(bipedlab-resident PRIVATE bipedlab_core bipedlab_sim bipedlab_net bipedlab_rec)
target_link_libraries(bipedlab-resident PRIVATE bipedlab_hw)  # --backend dynamixel
bipedlab_warnings(bipedlab-resident)

# bipedlab: the desktop application (ui/, Qt5) and its headless jobs (no display needed); the
# headless commands' plots are ui/'s Qt renderer, handed to the jobs as a PlotWriter
add_executable(bipedlab bipedlab_main.cc command_help.cc policy_commands.cc finalist_commands.cc
               rec_commands.cc identify_commands.cc fall_commands.cc fall_trials.cc)
target_link_libraries(bipedlab PRIVATE bipedlab_jobs bipedlab_ui bipedlab_sweep)
bipedlab_warnings(bipedlab)
