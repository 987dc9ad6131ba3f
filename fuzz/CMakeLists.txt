# libFuzzer targets (-DTEGEL_FUZZ=ON with clang, ASan + UBSan): docs/reliability.md.
# Each target runs for TEGEL_FUZZ_SECONDS in ctest (label fuzz) on its seed corpus
# fuzz/corpus/<target> (the regression inputs of every finding are in it too), writing new
# inputs under the build folder only; scripts/fuzz.sh TARGET SECONDS runs a real campaign.
set(TEGEL_FUZZ_SECONDS 5 CACHE STRING "seconds each fuzz target mutates in ctest")
set(FUZZ_TARGETS scene mesh cli image pipeline)
foreach(t ${FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE app)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${t} PRIVATE TEGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  set(dict "")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.dict)
    set(dict -dict=${CMAKE_CURRENT_SOURCE_DIR}/${t}.dict)
  endif()
  set(work ${CMAKE_BINARY_DIR}/fuzz/work_${t})
  set(extra "")
  if(t STREQUAL "pipeline")  # the scene seeds too (the large ones are skipped by the caps)
    set(extra ${CMAKE_CURRENT_SOURCE_DIR}/corpus/scene)
  endif()
  add_test(NAME fuzz_${t}
           COMMAND sh -c "mkdir -p '${work}' && exec \"$0\" \"$@\"" $<TARGET_FILE:fuzz_${t}>
                   -max_total_time=${TEGEL_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048 -max_len=16384 -seed=1
                   -print_final_stats=1 ${dict} ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${extra})
  set_tests_properties(fuzz_${t} PROPERTIES LABELS fuzz TIMEOUT 300
                       ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1;UBSAN_OPTIONS=print_stacktrace=1;LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
endforeach()
