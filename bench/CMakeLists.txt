add_executable(simulate_bench simulate_bench.cc)
target_link_libraries(simulate_bench PRIVATE hsd_model benchmark::benchmark)
