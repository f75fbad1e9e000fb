# SPDX-License-Identifier: MIT
# tvid-fw: the adaptive support computer as a Linux process (docs/DESIGN.md §2, §5).
# The application is libtvid's bus node (tvid/tvid_node.h, no OS calls); port_*.c are the buses;
# main.c the CLI (fw_args.c its number parsers, fw_innov.c the innovation detector's options).

add_executable(tvid-fw main.c fw_args.c fw_innov.c port_pipe.c port_socketcan.c)
target_link_libraries(tvid-fw PRIVATE tvid::tvid)
find_library(TVID_FW_LIBM m)
if(TVID_FW_LIBM)
    target_link_libraries(tvid-fw PRIVATE m)
endif()
# C99 plus POSIX.1-2008 (poll, sigaction, strtok_r, if_nametoindex, clock_gettime).
target_compile_definitions(tvid-fw PRIVATE _POSIX_C_SOURCE=200809L)
set_target_properties(tvid-fw PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(tvid-fw PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:${TVID_C_WARNINGS}>)
install(TARGETS tvid-fw RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
