# libFuzzer targets, one per reader of outside input. Built only in the
# fuzzing configuration (clang, -DHSD_FUZZ=ON); tools/test.sh runs each for a
# bounded time over the checked-in seed corpus.
foreach(target log_reader param_file signal_spec)
  add_executable(fuzz_${target} fuzz_${target}.cc)
  target_link_libraries(fuzz_${target} PRIVATE hsd_model)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(fuzz_requirements fuzz_requirements.cc)
target_link_libraries(fuzz_requirements PRIVATE hsd_controller)
target_link_options(fuzz_requirements PRIVATE -fsanitize=fuzzer)
