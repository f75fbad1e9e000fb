# SPDX-License-Identifier: MIT
# Toolchain file: libtvid (and its C tests) for bare-metal Arm Cortex-M with Debian's
# gcc-arm-none-eabi + libnewlib-arm-none-eabi, run under qemu-system-arm with semihosting.
#
#   cmake -S . -B build-m4f --toolchain cmake/arm-none-eabi.cmake -DTVID_ARM_CPU=cortex-m4f
#   cmake --build build-m4f && ctest --test-dir build-m4f     # every test runs under qemu
#
# TVID_ARM_CPU: cortex-m4f  -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard  (qemu mps2-an386)
#               cortex-m3   -mcpu=cortex-m3 -mfloat-abi=soft                    (qemu mps2-an385)
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
# No OS to link a test program against while CMake probes the compiler.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)

if(NOT DEFINED TVID_ARM_CPU)
    set(TVID_ARM_CPU cortex-m4f)
endif()
set(TVID_ARM_CPU ${TVID_ARM_CPU} CACHE STRING "Target core: cortex-m4f (hard float) or cortex-m3 (soft float)")
if(TVID_ARM_CPU STREQUAL "cortex-m4f")
    set(TVID_ARM_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
    set(TVID_QEMU_MACHINE mps2-an386)
elseif(TVID_ARM_CPU STREQUAL "cortex-m3")
    set(TVID_ARM_FLAGS "-mcpu=cortex-m3 -mthumb -mfloat-abi=soft")
    set(TVID_QEMU_MACHINE mps2-an385)
else()
    message(FATAL_ERROR "TVID_ARM_CPU must be cortex-m4f or cortex-m3, not '${TVID_ARM_CPU}'")
endif()
# -fno-math-errno: sqrtf becomes the vsqrt instruction without an errno slow path. libtvid never
# reads errno and passes only non-negative arguments to sqrt, so no result changes.
set(CMAKE_C_FLAGS_INIT "${TVID_ARM_FLAGS} -ffunction-sections -fdata-sections -fno-math-errno")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${TVID_ARM_FLAGS} -Wl,--gc-sections")

# add_test() on an executable target runs it through qemu (exit status = the image's exit(main())).
set(CMAKE_CROSSCOMPILING_EMULATOR ${CMAKE_CURRENT_LIST_DIR}/../tools/qemu_run.sh ${TVID_QEMU_MACHINE})
