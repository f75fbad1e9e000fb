# SPDX-License-Identifier: MIT
# firmware_sim tests, included from tests/c/CMakeLists.txt (where tvid_f64/tvid_f32 exist):
# - asc_f64 / asc_f32: the application logic (tests/c/test_asc.c) with a fake port;
# - fw_pipe: tvid-fw --bus pipe on a small candump log, output lines checked.
set(TVID_FW_DIR ${PROJECT_SOURCE_DIR}/firmware_sim)
foreach(prec f64 f32)
    set(target test_asc_${prec})
    add_executable(${target} ${PROJECT_SOURCE_DIR}/tests/c/test_asc.c ${TVID_FW_DIR}/asc.c)
    target_link_libraries(${target} PRIVATE tvid_${prec})
    if(TVID_TEST_LIBM)
        target_link_libraries(${target} PRIVATE ${TVID_TEST_LIBM})
    endif()
    target_include_directories(${target} PRIVATE ${TVID_FW_DIR} ${PROJECT_SOURCE_DIR}/tests/c)
    set_target_properties(${target} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
    if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
        target_compile_options(${target} PRIVATE ${TVID_TEST_C_WARNINGS} -O2)
    endif()
    add_test(NAME asc_${prec} COMMAND ${target})
    set_tests_properties(asc_${prec} PROPERTIES TIMEOUT 60 LABELS "unit;${prec};firmware")
endforeach()

add_test(NAME fw_pipe
         COMMAND ${CMAKE_COMMAND} -DFW=$<TARGET_FILE:tvid-fw> -DDATA=${TVID_FW_DIR}/testdata
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/fw_pipe -P ${TVID_FW_DIR}/test_pipe.cmake)
set_tests_properties(fw_pipe PROPERTIES TIMEOUT 60 LABELS "firmware")

find_program(TVID_FW_SH sh)
if(TVID_FW_SH)
    add_test(NAME fw_signal COMMAND ${TVID_FW_SH} ${TVID_FW_DIR}/test_signal.sh $<TARGET_FILE:tvid-fw>
                                    ${CMAKE_CURRENT_BINARY_DIR}/fw_signal)
    set_tests_properties(fw_signal PROPERTIES TIMEOUT 60 LABELS "firmware")
endif()
