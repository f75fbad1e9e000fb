# SPDX-License-Identifier: MIT
# C unit tests of libtvid (ctest). Every test source is built twice, against the
# double (tvid_f64) and the float (tvid_f32) library, because both precisions
# are shipped and their numerics differ; the tests pick their tolerances from
# TVID_REAL_FLOAT, which the library target propagates.

set(TVID_TEST_C_WARNINGS -Wall -Wextra -pedantic -Wshadow -Wstrict-prototypes
    -Wmissing-prototypes -Wundef -Wvla -Werror)

# ctest's TIMEOUT is a backstop against a hung test, never a check: no test's verdict depends on
# the machine's speed. Native runs take at most 0.5 s (detect_*, 10^7 samples), so 60 s is a 100x
# margin. Through an emulator (CMAKE_CROSSCOMPILING_EMULATOR: qemu for the Cortex-M builds,
# valgrind_wrap.sh for `make valgrind`) the tests are built with TVID_TEST_EMULATED, which
# shortens test_detect's long run to 10^6 samples (test_detect.c says why that loses nothing);
# the slowest emulated test, rls_f64 (30 min of windup in soft-float double), takes about a
# minute of CPU: 900 s leaves room for a machine whose two cores are both busy with other work.
if(CMAKE_CROSSCOMPILING_EMULATOR)
    set(TVID_TEST_TIMEOUT 900)
    set(TVID_TEST_DEFS TVID_TEST_EMULATED)
else()
    set(TVID_TEST_TIMEOUT 60)
endif()

# tvid_c_test(<name>): tests/c/test_<name>.c -> executables and ctest tests
# <name>_f64 and <name>_f32.
function(tvid_c_test name)
    foreach(prec f64 f32)
        set(target test_${name}_${prec})
        add_executable(${target} test_${name}.c)
        target_link_libraries(${target} PRIVATE tvid_${prec})
        find_library(TVID_TEST_LIBM m)
        if(TVID_TEST_LIBM)
            target_link_libraries(${target} PRIVATE m)
        endif()
        target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
        set_target_properties(${target} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
                                                   C_EXTENSIONS OFF)
        if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
            # -O2: the long-run tests (10^7 detector samples, 30 min of windup)
            # stay well inside the time budget even in an unoptimised build tree.
            target_compile_options(${target} PRIVATE ${TVID_TEST_C_WARNINGS} -O2)
        endif()
        target_compile_definitions(${target} PRIVATE ${TVID_TEST_DEFS})
        add_test(NAME ${name}_${prec} COMMAND ${target})
        set_tests_properties(${name}_${prec} PROPERTIES TIMEOUT ${TVID_TEST_TIMEOUT} LABELS "unit;${prec}")
    endforeach()
endfunction()

tvid_c_test(d2c)
tvid_c_test(rls)
tvid_c_test(iv) # closed-loop recursive IV (tvid_iv.c)
tvid_c_test(detect)
tvid_c_test(pipeline)
tvid_c_test(innov) # the innovation detector (tvid_innov.c)
tvid_c_test(pipeline_innov) # the pipeline's innovation detector, verdict and sparse retrieval
if(TVID_CAN) # the codec and the node are optional (TVID_CAN in the top-level CMakeLists.txt)
    tvid_c_test(can)
    tvid_c_test(node) # the bus node (tvid_node.c): receive policy, pipeline, bursts
endif()
if(TARGET tvid-fw) # firmware_sim: the pipe-port run and signals
    include(${PROJECT_SOURCE_DIR}/firmware_sim/tests.cmake)
endif()
tvid_c_test(coverage)
