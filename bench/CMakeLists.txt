# benchmarks print figures; they are run by ./lab bench (bench/run), never by ctest
