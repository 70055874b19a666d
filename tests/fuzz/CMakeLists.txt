# libFuzzer targets for the parsers (issue 12), built by the `fuzz` preset (clang, with
# address and undefined sanitizers) and run by scripts/fuzz. Seeds live in corpus/TARGET.
foreach(t nrrd raw_name scene policy_spec metaimage vti nifti)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE parz::sweep parz::scheduling parz::policies)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
