# libFuzzer targets for the parsers, built by the `fuzz` preset (clang, with
# address and undefined sanitizers) and run by scripts/fuzz. Seeds live in corpus/TARGET.
foreach(t nrrd raw_name scene policy_spec metaimage vti nifti)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE parz::sweep parz::scheduling parz::policies)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
# The report's input (run.json) and the sweep's (specs, results.jsonl) need the analysis
# module and the sweep engine of apps/.
add_executable(fuzz_report fuzz_report.cpp)
target_link_libraries(fuzz_report PRIVATE parz::sweep parz::analysis)
target_link_options(fuzz_report PRIVATE -fsanitize=fuzzer)
foreach(t sweep_spec npy)  # the sweep spec and results.jsonl; the cost image's .npy reader
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE parz_app)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
