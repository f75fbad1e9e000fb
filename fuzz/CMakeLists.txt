# SPDX-License-Identifier: MIT
# libFuzzer harnesses of libtvid (clang only): tools/fuzz.sh builds and runs them.
#   cmake -S fuzz -B build-fuzz -DCMAKE_C_COMPILER=clang && cmake --build build-fuzz
# libtvid is compiled from its sources with the project's warnings (-Werror), instrumented for
# the fuzzer and with AddressSanitizer + UndefinedBehaviorSanitizer, no recovery.
#   fuzz_pipeline_f64/_f32  configurations and sample streams through tvid_pipeline_step
#   fuzz_run_f64/_f32       tvid_pipeline_run (the batch form) against single steps
#   fuzz_detector_f64/_f32  one detector on an arbitrary trace
#   fuzz_d2c_f64/_f32       the inverse ZOH on arbitrary theta and T
#   fuzz_innov_f64/_f32     the innovation detector on arbitrary configurations and samples
#   fuzz_can                the CAN frame decoders against a reference decoder (when the codec exists)
#   fuzz_node_f64/_f32      the bus node (receive policy) on arbitrary frame sequences
cmake_minimum_required(VERSION 3.21)
project(tvid_fuzz LANGUAGES C)
if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "libFuzzer needs clang: -DCMAKE_C_COMPILER=clang")
endif()
get_filename_component(TVID_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
include(${TVID_ROOT}/cmake/tvid_warnings.cmake)
file(GLOB TVID_FUZZ_LIB_SOURCES ${TVID_ROOT}/libtvid/src/*.c)

set(SAN -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
# Small capacities: windows and delay lines wrap within a short input (same code paths).
set(SMALL TVID_MA_LEN_MAX=64 TVID_NK_MAX=16 TVID_DETECTORS_MAX=4)

foreach(prec IN ITEMS f64 f32)
    if(prec STREQUAL "f32")
        set(flt 1)
    else()
        set(flt 0)
    endif()
    add_library(tvid_fuzz_${prec} STATIC ${TVID_FUZZ_LIB_SOURCES})
    target_include_directories(tvid_fuzz_${prec} PUBLIC ${TVID_ROOT}/libtvid/include)
    target_compile_definitions(tvid_fuzz_${prec} PUBLIC TVID_REAL_FLOAT=${flt} ${SMALL})
    target_compile_options(tvid_fuzz_${prec} PRIVATE ${TVID_C_WARNINGS} PUBLIC ${SAN} -fsanitize=fuzzer-no-link -g -O1)
    target_link_options(tvid_fuzz_${prec} PUBLIC ${SAN})
    target_link_libraries(tvid_fuzz_${prec} PUBLIC m)
    set_target_properties(tvid_fuzz_${prec} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
    set(harnesses pipeline run detector d2c innov)
    if(EXISTS ${TVID_ROOT}/libtvid/src/tvid_node.c)
        list(APPEND harnesses node)
    endif()
    if(prec STREQUAL "f64" AND EXISTS ${TVID_ROOT}/libtvid/src/tvid_can.c)
        list(APPEND harnesses can)
    endif()
    foreach(h IN LISTS harnesses)
        if(h STREQUAL "can")
            set(exe fuzz_can)
        else()
            set(exe fuzz_${h}_${prec})
        endif()
        add_executable(${exe} fuzz_${h}.c)
        target_link_libraries(${exe} PRIVATE tvid_fuzz_${prec})
        target_compile_options(${exe} PRIVATE -fsanitize=fuzzer -Wall -Wextra -Werror)
        target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
        set_target_properties(${exe} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
    endforeach()
endforeach()
