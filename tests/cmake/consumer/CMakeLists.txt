# SPDX-License-Identifier: MIT
# A downstream project, exactly as a user writes one against an installed libtvid.
cmake_minimum_required(VERSION 3.16)
project(tvid_consumer LANGUAGES C)
find_package(tvid 0.1 REQUIRED)
add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE tvid::tvid)
