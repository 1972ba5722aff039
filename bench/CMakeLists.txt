# benchmarks print figures; they are run by ./lab bench (bench/run), never by ctest
add_executable(bench_sim bench_sim.cc)
target_link_libraries(bench_sim PRIVATE bipedlab_sim)
bipedlab_warnings(bench_sim)
