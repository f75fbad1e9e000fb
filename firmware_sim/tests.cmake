# SPDX-License-Identifier: MIT
# firmware_sim tests, included from tests/c/CMakeLists.txt (the node itself, tvid_node.c, is
# tested by tests/c/test_node.c as part of libtvid):
# - fw_port: the pipe port's candump parser and bad-line count (tests/c/test_port.c);
# - fw_pipe: tvid-fw --bus pipe on a small candump log, output lines checked (the default, the
#   innovation detector's burst), its usage errors;
# - fw_signal: lock-step burst on an open stdin, clean stop on SIGTERM / SIGINT.
set(TVID_FW_DIR ${PROJECT_SOURCE_DIR}/firmware_sim)

# fw_port: the pipe port alone (tests/c/test_port.c): timestamp range of the candump parser,
# bad lines counted and skipped.
add_executable(test_port ${PROJECT_SOURCE_DIR}/tests/c/test_port.c ${TVID_FW_DIR}/port_pipe.c)
target_link_libraries(test_port PRIVATE tvid_f64)
target_include_directories(test_port PRIVATE ${TVID_FW_DIR} ${PROJECT_SOURCE_DIR}/tests/c)
target_compile_definitions(test_port PRIVATE _POSIX_C_SOURCE=200809L)
set_target_properties(test_port PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(test_port PRIVATE ${TVID_TEST_C_WARNINGS} ${TVID_C_WARNINGS})
endif()
add_test(NAME fw_port COMMAND test_port)
set_tests_properties(fw_port PROPERTIES TIMEOUT 60 LABELS "firmware")
add_test(NAME fw_pipe
         COMMAND ${CMAKE_COMMAND} -DFW=$<TARGET_FILE:tvid-fw> -DDATA=${TVID_FW_DIR}/testdata
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/fw_pipe -DSCALE_FREE=${TVID_SCALE_FREE}
                 -DINNOV=${TVID_INNOV}
                 -P ${TVID_FW_DIR}/test_pipe.cmake)
set_tests_properties(fw_pipe PROPERTIES TIMEOUT 60 LABELS "firmware")

find_program(TVID_FW_SH sh)
if(TVID_FW_SH)
    add_test(NAME fw_signal COMMAND ${TVID_FW_SH} ${TVID_FW_DIR}/test_signal.sh $<TARGET_FILE:tvid-fw>
                                    ${CMAKE_CURRENT_BINARY_DIR}/fw_signal)
    set_tests_properties(fw_signal PROPERTIES TIMEOUT 60 LABELS "firmware")
endif()
