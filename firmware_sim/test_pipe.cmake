# SPDX-License-Identifier: MIT
# ctest fw_pipe: tvid-fw --bus pipe on testdata/small.log (4 samples, plus a python-can
# " R" suffix, a comment, a blank line, a duplicate, a foreign id, a wrong length, a
# malformed line and one lost sample). stdout must be exactly testdata/small.expected
# (candump -L lines only), stderr must carry the exact counters; testdata/reorder_tail.log with
# --reorder 2 checks the end of input (tvid_node_finish). When can-utils is
# installed, its log2long must read the output back (an independent parser).
# Usage: cmake -DFW=<tvid-fw> -DDATA=<testdata dir> -DOUT=<scratch dir> [-DSCALE_FREE=ON|OFF]
#        [-DINNOV=ON|OFF] -P test_pipe.cmake  (the build's TVID_SCALE_FREE, TVID_INNOV; default ON)
file(MAKE_DIRECTORY ${OUT})

execute_process(COMMAND ${FW} --bus pipe
                INPUT_FILE ${DATA}/small.log OUTPUT_FILE ${OUT}/small.out ERROR_FILE ${OUT}/small.err
                RESULT_VARIABLE rc TIMEOUT 20)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "tvid-fw exited with ${rc}")
endif()
file(READ ${OUT}/small.out got)
file(READ ${DATA}/small.expected want)
if(NOT got STREQUAL want)
    message(FATAL_ERROR "stdout differs from small.expected:\n--- got\n${got}--- want\n${want}")
endif()
file(READ ${OUT}/small.err err)
set(counters "frames=11 foreign=1 rejected=1 rej_rtr=0 rej_length=1 rej_data_type=0 rej_service=0 rej_node=0 rej_nonfinite=0 duplicate=1 late=0 samples=4 lost=1 bridged=1 gaps=0 resyncs=0 input_rejected=0 bursts=4 health_extra=0 bad_lines=1 tx_frames=24 tx_errors=0")
string(FIND "${err}" "tvid-fw: counters ${counters}\n" at)
if(at LESS 0)
    message(FATAL_ERROR "counters line missing or wrong in stderr:\n${err}")
endif()
string(FIND "${err}" "stdin line 10: not a classic candump -L frame" at)
if(at LESS 0)
    message(FATAL_ERROR "no diagnostic for the malformed line 10 in stderr:\n${err}")
endif()

# The end of the input with a reorder window (tvid_node_finish): the complete sample 3, waiting
# behind the incomplete 2, is processed and sent (stamped with the last line), 2 is lost.
execute_process(COMMAND ${FW} --bus pipe --reorder 2
                INPUT_FILE ${DATA}/reorder_tail.log OUTPUT_FILE ${OUT}/tail.out ERROR_FILE ${OUT}/tail.err
                RESULT_VARIABLE rc TIMEOUT 20)
file(STRINGS ${OUT}/tail.out tail_lines)
list(LENGTH tail_lines n)
file(READ ${OUT}/tail.err err)
set(counters "frames=7 foreign=0 rejected=0 rej_rtr=0 rej_length=0 rej_data_type=0 rej_service=0 rej_node=0 rej_nonfinite=0 duplicate=0 late=0 samples=3 lost=1 bridged=1 gaps=0 resyncs=0 input_rejected=0 bursts=3 health_extra=0 bad_lines=0 tx_frames=18 tx_errors=0")
string(FIND "${err}" "tvid-fw: counters ${counters}\n" at)
if(NOT rc EQUAL 0 OR NOT n EQUAL 18 OR at LESS 0)
    message(FATAL_ERROR "--reorder 2 at the end of input: rc ${rc}, ${n} lines (want 18):\n${err}")
endif()
list(GET tail_lines 16 det_of_3) # code 3, flags Bridged (0x20)
if(NOT det_of_3 STREQUAL "(1700000000.030000) vcan0 0D6#1410000300000020")
    message(FATAL_ERROR "detection frame of sample 3: ${det_of_3}")
endif()

find_program(LOG2LONG log2long)
if(LOG2LONG)
    execute_process(COMMAND ${LOG2LONG} INPUT_FILE ${OUT}/small.out OUTPUT_VARIABLE long
                    RESULT_VARIABLE rc TIMEOUT 20)
    string(REGEX MATCHALL "\\[8\\]" frames "${long}")
    list(LENGTH frames n)
    if(NOT rc EQUAL 0 OR NOT n EQUAL 24)
        message(FATAL_ERROR "can-utils log2long could not read the output (rc ${rc}, ${n} frames):\n${long}")
    endif()
endif()

# The innovation detector (--innov-dir): 8 frames a burst, AscInnovation (0DC) and AscVerdict (0DD)
# after omega_nm and before detection; the first sample's verdict frame: nothing valid, no
# verdict (source 0xFF), not retrieved (not estimating). The default burst stays 6 (above).
execute_process(COMMAND ${FW} --bus pipe --innov-dir 0,0,1,-1 --innov-dir 1,0,0,0 --innov-threshold 4
                        --innov-dwell 0.25 --innov-bin 0.5 --innov-ref-start 1 --retrieve-every 1
                INPUT_FILE ${DATA}/small.log OUTPUT_FILE ${OUT}/innov.out ERROR_FILE ${OUT}/innov.err
                RESULT_VARIABLE rc TIMEOUT 20)
file(STRINGS ${OUT}/innov.out innov_lines)
list(LENGTH innov_lines n)
file(READ ${OUT}/innov.err err)
if(DEFINED INNOV AND NOT INNOV)   # a build without the detector refuses the option, naming why
    string(FIND "${err}" "built without the innovation detector (TVID_INNOV=OFF)" at)
    if(NOT rc EQUAL 2 OR at LESS 0)
        message(FATAL_ERROR "--innov-dir without TVID_INNOV: rc ${rc} (want 2):\n${err}")
    endif()
else()
string(FIND "${err}" "innovation detector on, 2 direction(s), threshold 4, dwell 25 samples" at)
if(NOT rc EQUAL 0 OR NOT n EQUAL 32 OR at LESS 0)
    message(FATAL_ERROR "--innov-dir: rc ${rc}, ${n} lines (want 32):\n${err}")
endif()
list(GET innov_lines 4 t_of_0)
list(GET innov_lines 5 v_of_0)
list(GET innov_lines 7 h_of_0)
if(NOT t_of_0 STREQUAL "(1700000000.000000) vcan0 0DC#1402000000000000" OR
   NOT v_of_0 STREQUAL "(1700000000.000000) vcan0 0DD#141000000000FF00" OR
   NOT h_of_0 MATCHES "0D7#")
    message(FATAL_ERROR "innovation frames of sample 0: ${t_of_0} / ${v_of_0} / ${h_of_0}")
endif()
# Its options refuse bad values, naming the option (exit 2).
foreach(case "--innov-threshold;3|--innov-threshold needs the innovation detector"
             "--innov-dir;0,0,0,0|--innov-dir: need four numbers"
             "--innov-dir;1,2,3|--innov-dir: need four numbers"
             "--innov-dir;1,0,0,0;--innov-dwell;0.001|--innov-dwell: the duration rounds to no sample"
             "--innov-dir;1,0,0,0;--innov-lambda-v;1|--innov-lambda-v: need 0 < X < 1"
             "--innov-dir;1,0,0,0;--innov-delay-bins;0|--innov-delay-bins: need a whole number 1..32"
             "--innov-dir;1,0,0,0;--innov-threshold;0|--innov-threshold: need a number > 0"
             "--retrieve-every;4|--retrieve-every: more than 1 needs an empty parameter bank"
             "--retrieve-every;0|--retrieve-every: need a whole number"
             "--id-base;2027|--id-base: need 0..2026")
    string(FIND "${case}" "|" bar)
    string(SUBSTRING "${case}" 0 ${bar} args)
    math(EXPR bar "${bar} + 1")
    string(SUBSTRING "${case}" ${bar} -1 want)
    execute_process(COMMAND ${FW} ${args} INPUT_FILE ${DATA}/small.log OUTPUT_QUIET
                    ERROR_VARIABLE err RESULT_VARIABLE rc TIMEOUT 20)
    string(FIND "${err}" "tvid-fw: error: ${want}" at)
    if(NOT rc EQUAL 2 OR at LESS 0)
        message(FATAL_ERROR "tvid-fw ${args}: exit ${rc} (want 2), stderr lacks '${want}':\n${err}")
    endif()
endforeach()
endif()

# The command line: --help succeeds, a bad flag or value is a usage error (2).
execute_process(COMMAND ${FW} --help OUTPUT_VARIABLE help RESULT_VARIABLE rc)
string(FIND "${help}" "--bus pipe" at)
string(FIND "${help}" "--innov-dir A1,A2,B0,B1" at2)
if(NOT rc EQUAL 0 OR at LESS 0 OR at2 LESS 0)
    message(FATAL_ERROR "tvid-fw --help: rc ${rc}\n${help}")
endif()
foreach(bad "--no-such-flag" "--id-base;2033" "--det;Kedot,XX" "--max-hold;101" "--nk;0")
    execute_process(COMMAND ${FW} ${bad} INPUT_FILE ${DATA}/small.log OUTPUT_QUIET ERROR_QUIET
                    RESULT_VARIABLE rc TIMEOUT 20)
    if(NOT rc EQUAL 2)
        message(FATAL_ERROR "tvid-fw ${bad}: exit ${rc}, expected 2")
    endif()
endforeach()

# --det METHOD: every one of tvid.Detector's names is accepted (the scale-free ones refused by a
# build without them, naming the option); an unknown one, or a detector libtvid refuses, is a
# usage error that names it.
if(NOT DEFINED SCALE_FREE)
    set(SCALE_FREE ON)
endif()
foreach(method MA TICA CUSUM MA-REL TICA-REL MA-SIGMA CUSUM-SIGMA)
    execute_process(COMMAND ${FW} --det Kedot,${method},centre=0.02,n_s=10
                    INPUT_FILE ${DATA}/small.log OUTPUT_QUIET ERROR_VARIABLE err RESULT_VARIABLE rc TIMEOUT 20)
    if(method MATCHES "-" AND NOT SCALE_FREE)
        string(FIND "${err}" "TVID_SCALE_FREE=OFF" at)
        set(want 2)
    else()
        string(FIND "${err}" "1 detector(s)" at)
        set(want 0)
    endif()
    if(NOT rc EQUAL want OR at LESS 0)
        message(FATAL_ERROR "tvid-fw --det Kedot,${method}: exit ${rc} (want ${want}):\n${err}")
    endif()
endforeach()
foreach(case "Kedot,MA-FOO|unknown METHOD 'MA-FOO' (MA|TICA|CUSUM|MA-REL|TICA-REL|MA-SIGMA|CUSUM-SIGMA)"
             "Kedo,MA|unknown PARAM 'Kedo'" "Ke,TICA-REL|libtvid refuses 'Ke,TICA-REL'"
             "Ke,CUSUM,h=-1|libtvid refuses 'Ke,CUSUM,h=-1'")
    string(FIND "${case}" "|" bar)
    string(SUBSTRING "${case}" 0 ${bar} spec)
    math(EXPR bar "${bar} + 1")
    string(SUBSTRING "${case}" ${bar} -1 want)
    execute_process(COMMAND ${FW} --det ${spec} INPUT_FILE ${DATA}/small.log OUTPUT_QUIET
                    ERROR_VARIABLE err RESULT_VARIABLE rc TIMEOUT 20)
    string(FIND "${err}" "tvid-fw: error: --det: ${want}" at)
    if(NOT rc EQUAL 2 OR at LESS 0)
        message(FATAL_ERROR "tvid-fw --det ${spec}: exit ${rc} (want 2), stderr lacks '${want}':\n${err}")
    endif()
endforeach()
