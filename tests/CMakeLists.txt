# Every tests/test_*.cpp is one GoogleTest program, run under mpiexec at 1 and 2 ranks;
# programs named test_parallel_*.cpp also run at 3 and 4 ranks (oversubscribed on 2 cores).
# Every tests/cli/*.sh drives the crnfrac executable (bad input, end-to-end commands).
find_package(GTest REQUIRED)

add_library(crnfrac_test_main STATIC mpi_main.cpp)
target_link_libraries(crnfrac_test_main PUBLIC crnfrac_core GTest::gtest)

set(CRNFRAC_TEST_ENV
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
    # a singleton (no mpirun) crnfrac starts in 0.3 s instead of 1 s with these
    OMPI_MCA_ess_singleton_isolated=1 OMPI_MCA_pml=ob1 OMPI_MCA_btl=self,vader
    CRNFRAC=$<TARGET_FILE:crnfrac> CRNFRAC_SOURCE_DIR=${PROJECT_SOURCE_DIR})

function(crnfrac_add_mpi_test name np)
  set(test_name ${name}_np${np})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/work/${test_name})
  file(MAKE_DIRECTORY ${work})
  add_test(NAME ${test_name}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe ${MPIEXEC_PREFLAGS}
                   $<TARGET_FILE:${name}> ${MPIEXEC_POSTFLAGS}
           WORKING_DIRECTORY ${work})
  set_tests_properties(${test_name} PROPERTIES ENVIRONMENT "${CRNFRAC_TEST_ENV}" PROCESSORS ${np} LABELS "np${np}")
endfunction()

file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE crnfrac_test_main)
  set(rank_counts 1 2)
  if(name MATCHES "^test_parallel_")
    list(APPEND rank_counts 3 4)
  endif()
  foreach(np ${rank_counts})
    crnfrac_add_mpi_test(${name} ${np})
  endforeach()
endforeach()

file(GLOB cli_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.sh)
foreach(script ${cli_tests})
  get_filename_component(name ${script} NAME_WE)
  set(work ${CMAKE_CURRENT_BINARY_DIR}/work/cli_${name})
  file(MAKE_DIRECTORY ${work})
  add_test(NAME cli_${name} COMMAND bash ${script} WORKING_DIRECTORY ${work})
  # exit 77: skipped (a tool the test needs is missing, or mounting a tmpfs needs root), and the script says why
  set_tests_properties(cli_${name} PROPERTIES ENVIRONMENT "${CRNFRAC_TEST_ENV}" LABELS cli SKIP_RETURN_CODE 77)
endforeach()
# slurm.sh starts a one-node Slurm and uses its CPUs; it skips (77) where the daemons cannot start.
set_tests_properties(cli_slurm PROPERTIES LABELS "cli;slurm" SKIP_RETURN_CODE 77 PROCESSORS 2)

# The readers' fuzz harness: seeded random mutations of a valid sample, run file, fracture deck,
# generate deck and LAMMPS data file, 500 of each (tests/fuzz/fuzz_readers.cpp).
add_executable(fuzz_readers fuzz/fuzz_readers.cpp)
target_link_libraries(fuzz_readers PRIVATE crnfrac_core)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/work/fuzz_readers)
add_test(NAME fuzz_readers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz.sh $<TARGET_FILE:fuzz_readers>
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/work/fuzz_readers)
set_tests_properties(fuzz_readers PROPERTIES ENVIRONMENT "${CRNFRAC_TEST_ENV}" LABELS fuzz TIMEOUT 300)
