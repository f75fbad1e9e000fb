# SPDX-License-Identifier: MIT
# Bare-metal Cortex-M runtime and target images (added by the top-level CMakeLists.txt when
# configured with cmake/arm-none-eabi.cmake). See ASSURANCE.md, "Cortex-M4F".
#
#   tvid_target_rt          startup (vector table at 0x0, fault handlers that exit non-zero),
#                           SysTick counter, linker script, newlib + rdimon semihosting; linked
#                           into every executable of the cross build, the C tests included
#   tvid_target_run_f32/64  d2c test vectors and the recorded 20 s run through the pipeline,
#                           checked against the host build of the same precision
#                           (recorded_expected.h, generated here by tools/make_recorded_run.py)
#   tvid_target_cost        instructions per pipeline step (SysTick under -icount), measured
#                           stack, instance sizes: run by tools/target_cost.py
#   tvid_target_size        libtvid linked whole with nothing else: its map file gives the flash
#                           and RAM of the library and of the libm/libgcc parts it pulls in
#   tvid_target_image       an application of the bias-free estimator with the CAN codec, linked
#                           with --gc-sections against tvid_f32_lean (libtvid with every
#                           TVID_WITH_ option at 0): its map file gives the flash it costs

add_library(tvid_target_rt OBJECT startup.c systick.c)
target_include_directories(tvid_target_rt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(tvid_target_rt PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(tvid_target_rt PRIVATE -Wall -Wextra -Werror)
target_link_options(tvid_target_rt INTERFACE -nostartfiles --specs=rdimon.specs
                    -T${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld -Wl,-Map=$<TARGET_PROPERTY:NAME>.map)
target_link_libraries(tvid_target_rt INTERFACE m)

set(TVID_TARGET_WARNINGS -Wall -Wextra -Wconversion -Wdouble-promotion -Werror)

# The host Python with the tvid package (the project's .venv), for the expected outputs.
set(TVID_HOST_PYTHON "" CACHE FILEPATH "Python of the project venv (tvid importable), for target_run")
if(TVID_HOST_PYTHON)
    list(TRANSFORM TVID_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/ OUTPUT_VARIABLE _tvid_sources)
    foreach(prec IN ITEMS f32 f64)
        if(prec STREQUAL "f32")
            set(precision float)
        else()
            set(precision double)
        endif()
        set(expected ${CMAKE_CURRENT_BINARY_DIR}/${prec}/recorded_expected.h)
        add_custom_command(
            OUTPUT ${expected}
            COMMAND ${TVID_HOST_PYTHON} ${PROJECT_SOURCE_DIR}/tools/make_recorded_run.py expected
                    --precision ${precision} --out ${expected}
            DEPENDS ${PROJECT_SOURCE_DIR}/tools/make_recorded_run.py ${CMAKE_CURRENT_SOURCE_DIR}/recorded_run.h
                    ${_tvid_sources}
            COMMENT "Expected outputs of the recorded run from the host's ${precision} build"
            VERBATIM)
        add_executable(tvid_target_run_${prec} target_run.c ${expected})
        target_include_directories(tvid_target_run_${prec} PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/${prec})
        target_link_libraries(tvid_target_run_${prec} PRIVATE tvid_${prec} tvid_target_rt)
        set_target_properties(tvid_target_run_${prec} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
        target_compile_options(tvid_target_run_${prec} PRIVATE ${TVID_TARGET_WARNINGS})
        add_test(NAME target_run_${prec} COMMAND tvid_target_run_${prec})
        set_tests_properties(target_run_${prec} PROPERTIES TIMEOUT 300 LABELS "target;${prec}")
    endforeach()
else()
    message(STATUS "TVID_HOST_PYTHON not set: target_run_f32/f64 (checked against the host build) not built")
endif()

if(TVID_CAN) # the cost image measures the bus node too
    add_executable(tvid_target_cost target_cost.c)
    target_link_libraries(tvid_target_cost PRIVATE tvid_f32 tvid_target_rt)
    set_target_properties(tvid_target_cost PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
    target_compile_options(tvid_target_cost PRIVATE ${TVID_TARGET_WARNINGS})
    add_test(NAME target_cost COMMAND tvid_target_cost)
    set_tests_properties(target_cost PROPERTIES TIMEOUT 300 LABELS "target;f32")
endif()

add_executable(tvid_target_size target_size.c)
target_link_libraries(tvid_target_size PRIVATE -Wl,--whole-archive $<TARGET_FILE:tvid_f32> -Wl,--no-whole-archive m)
add_dependencies(tvid_target_size tvid_f32)
target_link_options(tvid_target_size PRIVATE -nostartfiles --specs=nosys.specs -Wl,--no-gc-sections
                    -T${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld -Wl,-Map=tvid_target_size.map)
set_target_properties(tvid_target_size PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(tvid_target_size PRIVATE ${TVID_TARGET_WARNINGS})

# The bias-free image (the estimator issue's 12 KB with the codec): what an application of the
# IV pipeline and the codec links, the options it does not use left out (tvid_common.h).
if(TARGET tvid_f32_lean)
    add_executable(tvid_target_image target_image.c)
    target_link_libraries(tvid_target_image PRIVATE tvid_f32_lean m)
    target_link_options(tvid_target_image PRIVATE -nostartfiles --specs=nosys.specs -Wl,--gc-sections
                        -T${CMAKE_CURRENT_SOURCE_DIR}/mps2.ld -Wl,-Map=tvid_target_image.map)
    set_target_properties(tvid_target_image PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
    target_compile_options(tvid_target_image PRIVATE ${TVID_TARGET_WARNINGS})
endif()
