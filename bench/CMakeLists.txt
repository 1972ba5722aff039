# benchmarks print figures; they are run by ./lab bench (bench/run), never by ctest
add_executable(bench_sim bench_sim.cc)
target_link_libraries(bench_sim PRIVATE bipedlab_sim)
bipedlab_warnings(bench_sim)
add_executable(bench_net bench_net.cc)
target_link_libraries(bench_net PRIVATE bipedlab_app)
bipedlab_warnings(bench_net)
