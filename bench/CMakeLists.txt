add_executable(simulate_bench simulate_bench.cc)
target_link_libraries(simulate_bench PRIVATE hsd_model benchmark::benchmark)
add_executable(control_bench control_bench.cc)
target_link_libraries(control_bench PRIVATE hsd_controller benchmark::benchmark)
