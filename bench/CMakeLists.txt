# benchmarks print figures; they are run by ./lab bench (bench/run), never by ctest
add_executable(bench_sim bench_sim.cc)
target_link_libraries(bench_sim PRIVATE bipedlab_sim)
bipedlab_warnings(bench_sim)
add_executable(bench_net bench_net.cc)
target_link_libraries(bench_net PRIVATE bipedlab_app)
bipedlab_warnings(bench_net)
add_executable(bench_acer bench_acer.cc)
target_link_libraries(bench_acer PRIVATE bipedlab_core)
bipedlab_warnings(bench_acer)
add_executable(bench_bus bench_bus.cc)  # the Dynamixel cycle against the emulator
target_link_libraries(bench_bus PRIVATE bipedlab_hw_emulator)
bipedlab_warnings(bench_bus)
