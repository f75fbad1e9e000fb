# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.21)
project(tvid VERSION 0.1.0 DESCRIPTION "Online identification of pilot adaptation" LANGUAGES C)

option(TVID_REAL_FLOAT "Build libtvid with float (instead of double) as tvid_real_t" OFF)
option(TVID_BUILD_TESTS "Build the C tests (ctest)" ${PROJECT_IS_TOP_LEVEL})
option(TVID_WERROR "Treat warnings as errors" ON)

# Bare metal (cmake/arm-none-eabi.cmake): the C tests and the target images run under qemu.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
    set(TVID_BAREMETAL ON)
else()
    set(TVID_BAREMETAL OFF)
endif()
# Per-function stack figures (.su) and call graphs (.ci) for tools/target_cost.py.
option(TVID_STACK_USAGE "Compile libtvid with -fstack-usage -fcallgraph-info=su" ${TVID_BAREMETAL})

# An unoptimised library would make every figure of the benchmark meaningless.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(TVID_SOURCES
    libtvid/src/tvid_common.c
    libtvid/src/tvid_rls.c
    libtvid/src/tvid_iv.c
    libtvid/src/tvid_rls_ud.c
    libtvid/src/tvid_d2c.c
    libtvid/src/tvid_detect.c
    libtvid/src/tvid_detect_sf.c
    libtvid/src/tvid_sigma.c
    libtvid/src/tvid_innov.c
    libtvid/src/tvid_pipeline.c
    libtvid/src/tvid_pipeline_innov.c
    libtvid/src/tvid_pipeline_run.c)
# The CAN codec and the bus node built on it are optional: OFF drops them from the library;
# their headers stay installed, their functions are absent, their tests and tvid-fw not built.
option(TVID_CAN "Build the CAN codec (tvid_can.c) and the bus node (tvid_node.c) into libtvid" ON)
# Options an image may leave out (tvid_common.h, TVID_WITH_*): OFF, libtvid's entry points never
# reach them and reject their configuration, so an application linked with --gc-sections carries
# none of their code (what the bias-free application with the codec links: ASSURANCE.md, the cost table).
option(TVID_SCALE_FREE "Scale-free detector kinds (TICA_REL, MA_REL, MA_SIGMA, CUSUM_SIGMA)" ON)
option(TVID_SIGMA "The pipeline's uncertainty (cfg.sigma)" ON)
option(TVID_RLS_UD "The RLS's UD covariance form (TVID_RLS_FORM_UD)" ON)
option(TVID_INNOV "The pipeline's innovation detector (cfg.innov_enabled)" ON)
set(TVID_OPTION_DEFINITIONS "")
foreach(_opt SCALE_FREE SIGMA RLS_UD INNOV)
    if(NOT TVID_${_opt})
        list(APPEND TVID_OPTION_DEFINITIONS TVID_WITH_${_opt}=0)
    endif()
endforeach()
if(TVID_CAN AND EXISTS ${PROJECT_SOURCE_DIR}/libtvid/src/tvid_can.c)
    list(APPEND TVID_SOURCES libtvid/src/tvid_can.c) # CAN frame codec (pure, no OS)
    if(EXISTS ${PROJECT_SOURCE_DIR}/libtvid/src/tvid_node.c)
        list(APPEND TVID_SOURCES libtvid/src/tvid_node.c) # the bus node: receive policy, pipeline, bursts
    endif()
endif()
if(TVID_BAREMETAL)
    # The RLS update's fixed 4x4 loops fully peeled (what -O3 does to them, without -O3's growth
    # elsewhere): straight-line code, no loop overhead per entry of P (tvid_rls_step's count on
    # the M4F: ASSURANCE.md, the cost table).
    set_source_files_properties(libtvid/src/tvid_rls.c PROPERTIES COMPILE_OPTIONS -fpeel-loops)
endif()

# docs/DESIGN.md §6: strict C99, and every warning that catches a numeric slip (TVID_C_WARNINGS,
# shared with the fuzzing build in fuzz/).
include(cmake/tvid_warnings.cmake)

# One function builds every precision variant from the same sources.
function(tvid_add_library name use_float)
    add_library(${name} ${ARGN} ${TVID_SOURCES})
    target_include_directories(${name} PUBLIC
        $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/libtvid/include>
        $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    if(use_float)
        target_compile_definitions(${name} PUBLIC TVID_REAL_FLOAT=1)
    else()
        target_compile_definitions(${name} PUBLIC TVID_REAL_FLOAT=0)
    endif()
    target_compile_definitions(${name} PUBLIC ${TVID_OPTION_DEFINITIONS})
    target_compile_options(${name} PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:${TVID_C_WARNINGS}>)
    if(TVID_BAREMETAL)
        set(_tvid_pic OFF) # no loader on the target: PIC would only cost a GOT indirection
    else()
        set(_tvid_pic ON)
    endif()
    set_target_properties(${name} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                                             POSITION_INDEPENDENT_CODE ${_tvid_pic})
    if(TVID_STACK_USAGE AND CMAKE_C_COMPILER_ID STREQUAL "GNU")
        target_compile_options(${name} PRIVATE -fstack-usage -fcallgraph-info=su)
    endif()
    find_library(TVID_LIBM m)
    if(TVID_LIBM)
        target_link_libraries(${name} PUBLIC m)
    endif()
endfunction()

tvid_add_library(tvid ${TVID_REAL_FLOAT})
add_library(tvid::tvid ALIAS tvid)

install(TARGETS tvid EXPORT tvidTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY libtvid/include/tvid DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT tvidTargets NAMESPACE tvid:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tvid)
configure_package_config_file(cmake/tvidConfig.cmake.in ${PROJECT_BINARY_DIR}/tvidConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tvid)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/tvidConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/tvidConfig.cmake ${PROJECT_BINARY_DIR}/tvidConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/tvid)

option(TVID_BUILD_FIRMWARE "Build firmware_sim (tvid-fw, Linux only)" ${PROJECT_IS_TOP_LEVEL})
if(TVID_BUILD_FIRMWARE AND TVID_CAN AND CMAKE_SYSTEM_NAME STREQUAL "Linux" AND EXISTS ${PROJECT_SOURCE_DIR}/firmware_sim/CMakeLists.txt)
    add_subdirectory(firmware_sim)
endif()

if(TVID_BUILD_TESTS)
    enable_testing()
    # Both precisions are always tested, whichever one is installed.
    tvid_add_library(tvid_f64 OFF STATIC)
    tvid_add_library(tvid_f32 ON STATIC)
    if(TVID_BAREMETAL AND TVID_CAN)
        # libtvid with every TVID_WITH_ option at 0, for the bias-free image (targets/cortex-m).
        tvid_add_library(tvid_f32_lean ON STATIC)
        target_compile_definitions(tvid_f32_lean PUBLIC TVID_WITH_SCALE_FREE=0 TVID_WITH_SIGMA=0 TVID_WITH_RLS_UD=0 TVID_WITH_INNOV=0)
    endif()
    if(TVID_BAREMETAL)
        # Startup, linker script and semihosting for every executable from here on: the C
        # tests below run unchanged on the emulated core (see ASSURANCE.md).
        add_subdirectory(targets/cortex-m)
        link_libraries(tvid_target_rt)
        # The tests print uint32_t with %u, which is unsigned long on arm-none-eabi: same width,
        # so the output is right; keep the warning visible, not fatal (libtvid stays -Werror).
        add_compile_options(-Wno-error=format)
    endif()
    add_subdirectory(tests/c)
    if(NOT TVID_BAREMETAL)
        add_subdirectory(bench)
        add_test(NAME cmake_package
                 COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                         -P ${PROJECT_SOURCE_DIR}/tests/cmake/package_test.cmake)
    endif()
endif()
