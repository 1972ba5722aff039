# benchmarks print figures; they are run by ./lab bench (bench/run), never by ctest
add_executable(bench_sim bench_sim.cc)
target_link_libraries(bench_sim PRIVATE bipedlab_sim)
bipedlab_warnings(bench_sim)
add_executable(bench_net bench_net.cc)
target_link_libraries(bench_net PRIVATE bipedlab_jobs)
bipedlab_warnings(bench_net)
add_executable(bench_acer bench_acer.cc)
target_link_libraries(bench_acer PRIVATE bipedlab_learning)
bipedlab_warnings(bench_acer)
add_executable(bench_bus bench_bus.cc)  # the Dynamixel cycle against the emulator
target_link_libraries(bench_bus PRIVATE bipedlab_hw_emulator)
bipedlab_warnings(bench_bus)
add_executable(bench_ip_fit bench_ip_fit.cc)  # the inverse-prediction fit vs PyTorch (torch_ip_fit.py)
target_link_libraries(bench_ip_fit PRIVATE bipedlab_jobs)
bipedlab_warnings(bench_ip_fit)
add_executable(bench_mcap bench_mcap.cc)  # the MCAP export's encodings vs the JSON baseline
target_link_libraries(bench_mcap PRIVATE bipedlab_rec bipedlab_sim)
bipedlab_warnings(bench_mcap)
