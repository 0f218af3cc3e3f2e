# libFuzzer targets (clang, ASan + UBSan): built by the address tree of tests/sanitize/ (see
# there and docs/robustness.md), never by the main build.
#
# Per target two tests (label fuzz):
#   <target>_regressions  runs every kept input once: the seeds, and the inputs that once made
#                         it fail (tests/fuzz/*_regressions/). Fast, and it fails at once if an
#                         old bug comes back.
#   <target>              fuzzes for SLUICE_FUZZ_SECONDS from those seeds. New interesting inputs
#                         go to <build>/fuzz/corpus_<target>/ (kept between runs of the same
#                         tree); a failing input is written to <build>/fuzz/artifacts/ and the test
#                         fails with the sanitizer report. Fix it, then copy the input into
#                         tests/fuzz/<target's>_regressions/.
set(fuzz_dir ${SLUICE_ROOT}/tests/fuzz)
set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts/)
file(MAKE_DIRECTORY ${artifacts})

# -timeout: seconds one input may take (a hang is a bug); -rss_limit_mb and -malloc_limit_mb: a
# loader that allocates what an input asks for without checking it against the input's size is
# a bug (the memory guard refuses such scenes before anything is allocated).
set(common_options -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024
                   -artifact_prefix=${artifacts} -print_final_stats=1)

function(sluice_fuzzer name seeds)
  add_executable(${name} ${fuzz_dir}/${name}.cpp)
  target_link_libraries(${name} PRIVATE sluice_light)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                                         -fno-sanitize-recover=all)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  file(MAKE_DIRECTORY ${corpus})
  add_test(NAME ${name}_regressions COMMAND ${name} -runs=0 ${common_options} ${ARGN} ${seeds})
  add_test(NAME ${name} COMMAND ${name} -max_total_time=${SLUICE_FUZZ_SECONDS} ${common_options}
                                ${ARGN} ${corpus} ${seeds})
  set_tests_properties(${name}_regressions ${name} PROPERTIES LABELS fuzz)
  # The fuzzing run starts from what the replay checked, so a known bug is reported once.
  set_tests_properties(${name} PROPERTIES DEPENDS ${name}_regressions)
endfunction()

sluice_fuzzer(fuzz_scene
              "${SLUICE_ROOT}/scenes;${SLUICE_ROOT}/tests/app/bad_scenes;${fuzz_dir}/scene_regressions"
              -dict=${fuzz_dir}/scene.dict -max_len=16384)
sluice_fuzzer(fuzz_cache "${fuzz_dir}/cache_seeds;${fuzz_dir}/cache_regressions"
              -max_len=16384)
