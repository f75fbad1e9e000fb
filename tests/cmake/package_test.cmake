# SPDX-License-Identifier: MIT
# ctest driver: install the build tree into a scratch prefix, then configure,
# build and run tests/cmake/consumer against it with find_package(tvid).
set(prefix "${BUILD_DIR}/package_test/prefix")
set(consumer_build "${BUILD_DIR}/package_test/consumer")
file(REMOVE_RECURSE "${BUILD_DIR}/package_test")
foreach(step
        "${CMAKE_COMMAND};--install;${BUILD_DIR};--prefix;${prefix}"
        "${CMAKE_COMMAND};-S;${SOURCE_DIR}/tests/cmake/consumer;-B;${consumer_build};-DCMAKE_PREFIX_PATH=${prefix}"
        "${CMAKE_COMMAND};--build;${consumer_build}"
        "${consumer_build}/consumer")
    execute_process(COMMAND ${step} RESULT_VARIABLE rc)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "package test step failed (${rc}): ${step}")
    endif()
endforeach()
