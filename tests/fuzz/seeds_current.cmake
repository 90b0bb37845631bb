# fuzz.seeds_current: make_fuzz_seeds's output must equal the committed corpus, file for file.
file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${SEEDS} ${SOURCE} ${OUT} RESULT_VARIABLE made)
if(NOT made EQUAL 0)
  message(FATAL_ERROR "make_fuzz_seeds failed (${made})")
endif()
file(GLOB_RECURSE generated RELATIVE ${OUT} ${OUT}/*)
foreach(name IN LISTS generated)
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUT}/${name} ${SOURCE}/tests/fuzz/corpus/${name}
                  RESULT_VARIABLE differs)
  if(NOT differs EQUAL 0)
    message(FATAL_ERROR "tests/fuzz/corpus/${name} is not what make_fuzz_seeds writes; regenerate it with "
                        "make_fuzz_seeds ${SOURCE} ${SOURCE}/tests/fuzz/corpus")
  endif()
endforeach()
list(LENGTH generated count)
message(STATUS "${count} seed files match the committed corpus")
