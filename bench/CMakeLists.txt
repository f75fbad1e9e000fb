# SPDX-License-Identifier: MIT
# The benchmark (see BENCHMARKS.md; `tvid bench` runs it and compares it with padasip/numpy):
#   tvid_bench      libtvid in double (links tvid_f64)
#   tvid_bench_f32  the same program on libtvid in float (links tvid_f32)
# Both read (e, u) samples and print JSON lines; `tvid_bench --help` for the options.
# The figures are only meaningful for optimised code: configure with
# -DCMAKE_BUILD_TYPE=RelWithDebInfo (-O2, the flags the figures in BENCHMARKS.md quote) or Release.

foreach(lib IN ITEMS tvid_f64 tvid_f32)
    if(NOT TARGET ${lib})
        message(STATUS "tvid bench: target ${lib} does not exist (it comes with TVID_BUILD_TESTS); "
                       "not building the benchmark")
        return()
    endif()
endforeach()

get_property(_tvid_bench_multi GLOBAL PROPERTY GENERATOR_IS_MULTI_CONFIG)
if(NOT _tvid_bench_multi AND NOT CMAKE_BUILD_TYPE)
    message(STATUS "tvid bench: CMAKE_BUILD_TYPE is empty, so libtvid is compiled without "
                   "optimisation and tvid_bench would time unoptimised code; `tvid bench` then "
                   "compiles its own -O2 copy. Use -DCMAKE_BUILD_TYPE=RelWithDebInfo or Release.")
endif()

foreach(variant IN ITEMS f64 f32)
    if(variant STREQUAL "f64")
        set(exe tvid_bench)
    else()
        set(exe tvid_bench_f32)
    endif()
    add_executable(${exe} tvid_bench.c)
    # The library target carries the include path and TVID_REAL_FLOAT (PUBLIC).
    target_link_libraries(${exe} PRIVATE tvid_${variant})
    set_target_properties(${exe} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
    target_compile_options(${exe} PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:${TVID_C_WARNINGS}>)
    # Reported in the benchmark's output, so an unoptimised build is recognisable.
    target_compile_definitions(${exe} PRIVATE "TVID_BENCH_BUILD_TYPE=\"$<CONFIG>\"")
endforeach()
