# bipedlab-resident: the program on the robot (core + sim backend; no Qt)
add_executable(bipedlab-resident resident_main.cc)
target_link_libraries(bipedlab-resident PRIVATE bipedlab_core bipedlab_sim)
bipedlab_warnings(bipedlab-resident)
