#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""What libtvid costs on the Cortex-M4F, in one table (`make target-cost`).

From a cross build (cmake --toolchain cmake/arm-none-eabi.cmake, default build-m4f):
  instructions  tvid_target_cost under qemu -icount shift=0: SysTick ticks once per 40
                instructions, deterministically; each call timed alone, the timing overhead
                (measured on an empty call) subtracted; the default pipeline (its covariance
                form TVID_RLS_FORM_DEFAULT, UD in this float build) and beside it the paper's
                conventional form
  flash, RAM    arm-none-eabi-size of libtvid_f32.a's objects; the map of tvid_target_size
                (libtvid linked whole with nothing else) for the libm/libc/libgcc parts it
                pulls in; no heap: no allocator symbol is referenced by any libtvid object;
                the map of tvid_target_image for the libtvid text an application of the
                bias-free estimator with the codec links (options off, --gc-sections)
  stack         worst-case call chain of every public function: the -fstack-usage figures
                (.su) along GCC's call graph (-fcallgraph-info=su, .ci), the library
                functions it calls (libm, memcpy) bounded from their disassembly (every push,
                vpush and sp subtraction counted), and the measured high-water mark beside it
  instances     sizeof of every instance type in the target build (n_s = TVID_MA_LEN_MAX =
                1500); the pipeline also with TVID_DETECTORS_MAX 2 (the paper's two detectors)
  bus node      tvid_node_rx per received frame pair (the e frame, and the u frame that
                completes the sample: pipeline step + 6-frame burst), the node's own share
                beside the pipeline step, its text, tvid_node_t; the emit callback is the
                application's (an indirect call: its stack is not in the static bound)
  scale-free    one tvid_detector_step of each scale-free kind (TICA_REL, MA_REL, MA_SIGMA,
                CUSUM_SIGMA) on the pipeline's Kedot trace, n_s 1500; the text of
                tvid_detect_sf.c (where they live) on its own line
  IV            tvid_iv_step alone, and the pipeline step with TVID_ESTIMATOR_IV, on the recorded
                run with a stand-in forcing function; the bias-free application's libtvid text
                (tvid_target_image: the IV pipeline and the CAN codec, the TVID_WITH_ options at
                0, --gc-sections) against the estimator issue's 12 KB, reported; the chain,
                tvid_iv and the codec as whole objects beside it
Exit status 1 when a budget is exceeded: > 1000 instructions per steady-state step (the default
pipeline: the paper's, in the float default's UD form), > 8192 bytes of text in the paper's
estimation chain (tvid_common, tvid_rls, tvid_d2c, tvid_detect, tvid_pipeline), > 28672 bytes in
the whole library, any heap use, > 512 bytes of stack on any call chain. The whole library is a
set of options an image links together (the CAN codec, the bus node tvid_node, the scale-free
kinds tvid_detect_sf, the UD form tvid_rls_ud, the IV tvid_iv, the uncertainty tvid_sigma, the
innovation detector tvid_innov, the host batch form): its budget grows with the options, while
the estimation chain, the part every image runs, keeps its 8 KB. The estimator issue's targets
for the IV (<= 1800 instructions per pipeline step, <= 12 KB of text with the codec) and the
innovation issue's (<= 500 instructions per sample beside the paper's step) are printed as met
or NOT met; they are targets of open work, not gates.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import cost_table  # beside this script: the document's table, rendered from the same figures

ROOT = Path(__file__).resolve().parent.parent
BUDGET = {"instr_per_step": 1000, "text": 8192, "text_all": 28672, "stack": 512}
TARGET_IV = {"instr_per_step": 1800, "text": 12288}   # the estimator issue's targets: reported, not gates
TARGET_INNOV = {"instr_per_step": 500}                 # the innovation issue's: on top of the paper's step
ALLOCATORS = {"malloc", "calloc", "realloc", "free", "_sbrk", "_sbrk_r", "_malloc_r", "_free_r",
              "_calloc_r", "_realloc_r", "sbrk", "aligned_alloc", "posix_memalign", "alloca"}
TOOL = "arm-none-eabi-"


def run(cmd, **kw) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw).stdout


# ----------------------------------------------------------------------------- instructions

def measure(build: Path, machine: str):
    env = dict(os.environ, TVID_QEMU_ICOUNT="1")
    image = build / "targets" / "cortex-m" / "tvid_target_cost"
    p = subprocess.run([str(ROOT / "tools" / "qemu_run.sh"), machine, str(image)], env=env,
                       capture_output=True, text=True, timeout=900)
    if p.returncode != 0:
        sys.exit(f"target_cost: {image.name} exited {p.returncode}\n{p.stdout}{p.stderr}")
    cost, size, stack, config = {}, {}, {}, {}
    for line in p.stdout.splitlines():
        f = line.split()
        if f[:1] == ["cost"]:
            kv = dict(zip(f[2::2], (int(x) for x in f[3::2])))
            cost[f[1]] = kv
        elif f[:1] == ["size"]:
            size[f[1]] = int(f[2])
        elif f[:1] == ["stack"]:
            stack[f[1]] = int(f[2])
        elif f[:1] == ["config"]:
            config.update(dict(zip(f[1::2], (int(x) for x in f[2::2]))))
    return cost, size, stack, config


# ----------------------------------------------------------------------------- flash and RAM

def library_sizes(lib: Path):
    out = run([TOOL + "size", str(lib)])
    objs = {}
    for line in out.splitlines()[1:]:
        f = line.split()
        name = re.sub(r"\.c\.obj$|\.c\.o$", "", f[5])
        objs[name] = {"text": int(f[0]), "data": int(f[1]), "bss": int(f[2])}
    return objs


def map_sizes(mapfile: Path):
    """Bytes per (archive, member) in the flash (.text/.rodata/...) and RAM (.data/.bss) of a map."""
    flash, ram = {}, {}
    section = None
    pending = None
    for line in mapfile.read_text().splitlines():
        m = re.match(r"^(\.[\w.]+)\s", line)
        if m:
            section = m.group(1)
        if pending is not None:
            line = pending + " " + line.strip()
            pending = None
        m = re.match(r"^ (\.[\w.$]+)\s*$", line)
        if m:
            pending = line
            continue
        m = re.match(r"^ (\.[\w.$]+)\s+0x[0-9a-f]+\s+0x([0-9a-f]+)\s+(\S+)", line)
        if not m or section is None:
            continue
        size = int(m.group(2), 16)
        src = m.group(3)
        am = re.search(r"([\w.+-]+\.a)\(([^)]+)\)$", src)
        key = (am.group(1), am.group(2)) if am else ("(image)", Path(src).name)
        if section in (".data", ".bss"):
            ram[key] = ram.get(key, 0) + size
        elif section in (".isr_vector", ".text", ".ARM.exidx", ".ARM.extab"):
            flash[key] = flash.get(key, 0) + size
    return flash, ram


def undefined_symbols(lib: Path):
    syms = set()
    for line in run([TOOL + "nm", "-u", str(lib)]).splitlines():
        f = line.split()
        if len(f) == 2 and f[0] == "U":
            syms.add(f[1])
    return syms


def detector_sizes(build: Path, cflags):
    """sizeof(tvid_pipeline_t) with TVID_DETECTORS_MAX = 2 and 4 (n_s 1500), from a probe object."""
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text('#include "tvid/tvid.h"\n'
                       "char probe_pipeline[sizeof(tvid_pipeline_t)];\n"
                       "char probe_detector[sizeof(tvid_detector_t)];\n"
                       "char probe_rls[sizeof(tvid_rls_t)];\n")
        for nd in (2, 4):
            obj = Path(tmp) / f"probe{nd}.o"
            subprocess.run([TOOL + "gcc", *cflags, "-std=c99", "-fno-common", "-DTVID_REAL_FLOAT=1",
                            f"-DTVID_DETECTORS_MAX={nd}", "-I", str(ROOT / "libtvid" / "include"), "-c",
                            str(src), "-o", str(obj)], check=True)
            for line in run([TOOL + "nm", "-S", str(obj)]).splitlines():
                f = line.split()
                if len(f) == 4 and f[3].startswith("probe_"):
                    res[(nd, f[3][6:])] = int(f[1], 16)
    return res


# ----------------------------------------------------------------------------- stack

def parse_ci(files):
    """GCC -fcallgraph-info=su: nodes with their own frame, and call edges."""
    frames, kinds, edges = {}, {}, {}
    for ci in files:
        text = ci.read_text()
        for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
            title, label = m.group(1), m.group(2)
            sm = re.search(r"\\n(\d+) bytes \(([\w,]+)\)", label)
            if sm:
                frames[title] = int(sm.group(1))
                kinds[title] = sm.group(2)
        for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            edges.setdefault(m.group(1), set()).add(m.group(2))
    return frames, kinds, edges


def parse_su(files):
    su = {}
    for f in files:
        for line in f.read_text().splitlines():
            loc, size, kind = line.split("\t")
            su[loc.rsplit(":", 1)[1]] = (int(size), kind)
    return su


def disassembly_frames(elf: Path):
    """Upper bound of each function's own frame from its instructions, and its calls."""
    frames, calls = {}, {}
    cur = None
    for line in run([TOOL + "objdump", "-d", "--no-show-raw-insn", str(elf)]).splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:", line)
        if m:
            cur = m.group(1)
            frames[cur] = 0
            calls[cur] = set()
            continue
        if cur is None or "\t" not in line:
            continue
        ins = line.split("\t", 1)[1].strip()
        m = re.match(r"(push|stmdb)(?:\.w)?\s+(?:sp!,\s*)?\{([^}]*)\}", ins)
        if m:
            frames[cur] += 4 * count_regs(m.group(2))
        m = re.match(r"vpush\s+\{([^}]*)\}", ins)
        if m:
            regs = count_regs(m.group(1))
            frames[cur] += (8 if "d" in m.group(1) else 4) * regs
        m = re.match(r"sub(?:s|w)?(?:\.w)?\s+sp,\s*(?:sp,\s*)?#(\d+)", ins)
        if m:
            frames[cur] += int(m.group(1))
        m = re.match(r"(bl|b\.w|b)\s+[0-9a-f]+ <([^>+]+)>", ins)
        if m and m.group(2) != cur:
            calls[cur].add(m.group(2))
    return frames, calls


def count_regs(spec: str) -> int:
    n = 0
    for part in spec.replace(" ", "").split(","):
        if "-" in part:
            a, b = part.split("-")
            n += int(re.sub(r"\D", "", b)) - int(re.sub(r"\D", "", a)) + 1
        elif part:
            n += 1
    return n


def worst_stack(fn, frames, edges, ext_frames, ext_calls, seen=()):
    """(bytes, chain) of the deepest call chain from fn."""
    if fn in seen:
        raise RuntimeError(f"recursion through {fn}: no static stack bound")
    if fn == "__indirect_call":
        return 0, ["(emit callback)"]  # the application's callback: not libtvid's to bound
    if fn in frames:
        own, callees = frames[fn], edges.get(fn, set())
    else:
        name = {"memcpy": "memcpy", "memset": "memset"}.get(fn, fn)
        if name not in ext_frames:
            raise RuntimeError(f"no stack figure for {fn}")
        own, callees, fn = ext_frames[name], ext_calls.get(name, set()), name
    best = (0, [])
    for c in sorted(callees):
        r = worst_stack(c, frames, edges, ext_frames, ext_calls, seen + (fn,))
        if r[0] > best[0]:
            best = r
    return own + best[0], [fn.rsplit(":", 1)[-1]] + best[1]


# ----------------------------------------------------------------------------- main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", type=Path, default=ROOT / "build-m4f")
    ap.add_argument("--machine", default="mps2-an386")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    ap.add_argument("--update-doc", type=Path, metavar="DOC",
                    help="also rewrite DOC's cost table (ASSURANCE.md) from these figures")
    a = ap.parse_args(argv)
    b = a.build_dir
    tdir = b / "targets" / "cortex-m"
    lib = b / "libtvid_f32.a"
    cflags = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]

    cost, size, mstack, config = measure(b, a.machine)
    overhead = cost["timing_overhead"]["instr_total"] / cost["timing_overhead"]["calls"]

    def per_call(name, steady=True):
        c = cost[name]
        n, tot = (c["steady_calls"], c["steady_instr"]) if steady else (c["calls"], c["instr_total"])
        return tot / n - overhead

    objs = library_sizes(lib)
    flash, ram = map_sizes(tdir / "tvid_target_size.map")
    undef = undefined_symbols(lib)
    heap = sorted(undef & ALLOCATORS)
    probes = detector_sizes(b, cflags)

    objdir = b / "CMakeFiles" / "tvid_f32.dir" / "libtvid" / "src"
    frames, kinds, edges = parse_ci(sorted(objdir.glob("*.ci")))
    su = parse_su(sorted(objdir.glob("*.su")))
    ext_frames, ext_calls = disassembly_frames(tdir / "tvid_target_size")
    public = sorted(f for f in frames if f.startswith("tvid_"))
    chains = {f: worst_stack(f, frames, edges, ext_frames, ext_calls) for f in public}
    dynamic = sorted(f for f, (s, k) in su.items() if k != "static")

    lib_text = sum(o["text"] for o in objs.values())
    lib_data = sum(o["data"] for o in objs.values())
    lib_bss = sum(o["bss"] for o in objs.values())
    # The paper's estimation chain: without the codec, the node, the scale-free detector kinds and
    # the UD form of the RLS update (tvid_rls_ud: an option, like the scale-free kinds), the IV and
    # the uncertainty (tvid_sigma, opt-in too), the batch form for hosts (tvid_pipeline_run), the
    # innovation detector and the pipeline's stage of it with the verdict's reader (tvid_innov,
    # tvid_pipeline_innov: an option; what an image of the paper's bank links of the stage is
    # the lifecycle calls, measured in innov_stage_linked below).
    core_text = sum(o["text"] for n, o in objs.items()
                    if n not in ("tvid_can", "tvid_node", "tvid_detect_sf", "tvid_rls_ud", "tvid_iv", "tvid_sigma",
                                 "tvid_pipeline_run", "tvid_innov", "tvid_pipeline_innov"))
    sigma_text = objs.get("tvid_sigma", {}).get("text", 0)
    run_text = objs.get("tvid_pipeline_run", {}).get("text", 0)
    iv_text = objs.get("tvid_iv", {}).get("text", 0)
    rls_ud_text = objs.get("tvid_rls_ud", {}).get("text", 0)
    node_text = objs.get("tvid_node", {}).get("text", 0)
    sf_text = objs.get("tvid_detect_sf", {}).get("text", 0)
    budget_text = lib_text - node_text - sf_text
    by_archive = {}
    for (arch, _), n in flash.items():
        by_archive[arch] = by_archive.get(arch, 0) + n
    ram_by_archive = {}
    for (arch, _), n in ram.items():
        ram_by_archive[arch] = ram_by_archive.get(arch, 0) + n
    worst_fn = max(chains, key=lambda f: chains[f][0])

    step = per_call("pipeline_step")
    res = {
        "instr_per_step_steady": round(step, 1),
        "instr_per_step_all": round(per_call("pipeline_step", steady=False), 1),
        "instr_step_max": cost["pipeline_step"]["instr_max"],
        "instr_rls_step": round(per_call("rls_step"), 1),
        "instr_d2c": round(per_call("d2c"), 1),
        "instr_detector_ma": round(per_call("detector_step_ma"), 1),
        # one detector of each scale-free kind on the same Kedot trace (not in the pipeline)
        "instr_detector_scale_free": {k: round(per_call(f"detector_step_{k}"), 1)
                                      for k in ("tica_rel", "ma_rel", "ma_sigma", "cusum_sigma")
                                      if f"detector_step_{k}" in cost},
        "instr_pipeline_check": cost["pipeline_check"]["instr_total"],
        "timing_overhead": overhead,
        "samples": cost["pipeline_step"]["calls"],
        "steady_samples": cost["pipeline_step"]["steady_calls"],
        "lib_text": lib_text, "lib_core_text": core_text, "lib_data": lib_data, "lib_bss": lib_bss,
        "objects": objs,
        "linked_flash_by_archive": by_archive, "linked_ram_by_archive": ram_by_archive,
        "heap_symbols": heap,
        "stack_static": {f: chains[f][0] for f in public},
        "stack_worst_chain": chains[worst_fn][1],
        "stack_measured": {"pipeline_step": cost["pipeline_step"]["stack"], "rls_step": cost["rls_step"]["stack"],
                           "d2c": cost["d2c"]["stack"], "detector_step": cost["detector_step_ma"]["stack"],
                           "pipeline_check": cost["pipeline_check"]["stack"], **mstack},
        "sizes": size, "config": config,
        "pipeline_t_2_detectors": probes.get((2, "pipeline")),
        "pipeline_t_4_detectors": probes.get((4, "pipeline")),
        "lib_text_without_node": budget_text, "node_text": node_text, "detect_sf_text": sf_text,
        "rls_ud_text": rls_ud_text, "iv_text": iv_text, "sigma_text": sigma_text, "run_text": run_text,
        "budget": BUDGET, "target_iv": TARGET_IV,
    }
    if "pipeline_step_iv" in cost:  # the closed-loop IV, same samples, a stand-in ft
        res["instr_iv_step"] = round(per_call("iv_step"), 1)
        res["instr_per_step_steady_iv"] = round(per_call("pipeline_step_iv"), 1)
        res["stack_measured"]["pipeline_step_iv"] = cost["pipeline_step_iv"]["stack"]
    if "pipeline_step_iv_t" in cost:  # the IV with its tracking options (boost, hold)
        res["instr_per_step_steady_iv_t"] = round(per_call("pipeline_step_iv_t"), 1)
        res["stack_measured"]["pipeline_step_iv_t"] = cost["pipeline_step_iv_t"]["stack"]
    # The covariance form of the default configuration (tvid_rls.h, TVID_RLS_FORM_DEFAULT: UD in a
    # float build with the UD form): pipeline_step and rls_step above are in it; the paper's
    # conventional form is measured beside it on the same samples.
    res["rls_form_default"] = "ud" if config.get("rls_form_default") == 1 else "conventional"
    if "rls_step_conventional" in cost:
        res["instr_rls_step_conventional"] = round(per_call("rls_step_conventional"), 1)
        res["instr_per_step_steady_conventional"] = round(per_call("pipeline_step_conventional"), 1)
        res["stack_measured"]["rls_step_conventional"] = cost["rls_step_conventional"]["stack"]
        res["stack_measured"]["pipeline_step_conventional"] = cost["pipeline_step_conventional"]["stack"]
    if res["rls_form_default"] == "ud":   # the UD form's own figures, under their earlier names
        res["instr_rls_step_ud"] = res["instr_rls_step"]
        res["instr_per_step_steady_ud"] = res["instr_per_step_steady"]
        res["stack_measured"]["rls_step_ud"] = res["stack_measured"]["rls_step"]
    # the estimation chain with the UD form's text, what a float image of the default links and runs
    res["lib_core_text_with_ud"] = core_text + rls_ud_text
    if "innov_step" in cost:  # the innovation detector beside the pipeline, same samples
        res["instr_innov_step"] = round(per_call("innov_step"), 1)
        res["instr_innov_step_bank"] = round(per_call("innov_step_bank"), 1)
        res["stack_measured"]["innov_step"] = cost["innov_step_bank"]["stack"]
        res["innov_text"] = objs.get("tvid_innov", {}).get("text", 0)
        res["innov_stage_text"] = objs.get("tvid_pipeline_innov", {}).get("text", 0)
        res["target_innov"] = TARGET_INNOV
    if "pipeline_step_innov" in cost:  # the same detector as a stage of the pipeline (tvid_pipeline.h)
        res["instr_per_step_steady_innov"] = round(per_call("pipeline_step_innov"), 1)
        res["instr_innov_on_top"] = round(res["instr_per_step_steady_innov"] - step, 1)
        res["instr_per_step_steady_innov_sparse"] = round(per_call("pipeline_step_innov_sparse"), 1)
        res["instr_innov_sparse_on_top"] = round(res["instr_per_step_steady_innov_sparse"] - step, 1)
        res["stack_measured"]["pipeline_step_innov"] = cost["pipeline_step_innov"]["stack"]
        res["stack_measured"]["pipeline_step_innov_sparse"] = cost["pipeline_step_innov_sparse"]["stack"]
    if "pipeline_step_sigma" in cost:  # the uncertainty (tvid_sigma), same samples
        res["instr_per_step_steady_sigma"] = round(per_call("pipeline_step_sigma"), 1)
        res["stack_measured"]["pipeline_step_sigma"] = cost["pipeline_step_sigma"]["stack"]
    if "node_rx_u_burst" in cost:
        res["instr_node_rx_e"] = round(per_call("node_rx_e"), 1)
        res["instr_node_rx_u_burst"] = round(per_call("node_rx_u_burst"), 1)
        res["instr_node_pair"] = round(res["instr_node_rx_e"] + res["instr_node_rx_u_burst"], 1)
        res["instr_node_own"] = round(res["instr_node_pair"] - step, 1)
        res["instr_node_pair_max_u"] = cost["node_rx_u_burst"]["instr_max"]
        res["instr_node_finish"] = cost["node_finish"]["instr_total"]
        res["node_pairs"] = cost["node_rx_u_burst"]["calls"]
        res["node_steady_pairs"] = cost["node_rx_u_burst"]["steady_calls"]
        res["stack_measured"]["node_rx"] = cost["node_rx_u_burst"]["stack"]
        res["stack_measured"]["node_finish"] = cost["node_finish"]["stack"]

    form = {"ud": "UD", "conventional": "conventional"}[res["rls_form_default"]]
    print(f"libtvid on {a.machine} (Cortex-M4F, float build, {b.name}): cost of the default pipeline "
          f"(the paper's RLS-ARX nk 28, d2c, 2 MA detectors n_s 1500; covariance update: {form}, "
          f"the float default)")
    print(f"  instructions per pipeline step  {step:7.0f}  steady state ({res['steady_samples']} estimating samples "
          f"of {res['samples']}), budget {BUDGET['instr_per_step']}")
    print(f"      of which  tvid_rls_step {res['instr_rls_step']:.0f}, tvid_d2c {res['instr_d2c']:.0f}, "
          f"tvid_detector_step (MA) {res['instr_detector_ma']:.0f} each")
    if "instr_rls_step_conventional" in res:
        print(f"      the paper's conventional covariance update: tvid_rls_step {res['instr_rls_step_conventional']:.0f} "
              f"({form} {res['instr_rls_step']:.0f}); measured stack {res['stack_measured']['rls_step_conventional']}; "
              f"the pipeline step with it {res['instr_per_step_steady_conventional']:.0f}")
    if "instr_per_step_steady_sigma" in res:
        print(f"      the pipeline step with the uncertainty (tvid_sigma: 4 more tvid_d2c) "
              f"{res['instr_per_step_steady_sigma']:.0f}; measured stack {res['stack_measured']['pipeline_step_sigma']}; "
              f"text of tvid_sigma {res['sigma_text']} B")
    if "instr_per_step_steady_iv" in res:
        iv_met = res["instr_per_step_steady_iv"] <= TARGET_IV["instr_per_step"]
        print(f"  instructions per step, IV       {res['instr_per_step_steady_iv']:7.0f}  steady state, the pipeline "
              f"with TVID_ESTIMATOR_IV (target {TARGET_IV['instr_per_step']}: {'met' if iv_met else 'NOT met'}); "
              f"tvid_iv_step alone {res['instr_iv_step']:.0f}; measured stack {res['stack_measured']['pipeline_step_iv']}")
    if "instr_per_step_steady_iv_t" in res:
        print(f"      the pipeline step with the IV's tracking options (boost 0.98, hold) "
              f"{res['instr_per_step_steady_iv_t']:.0f}; measured stack {res['stack_measured']['pipeline_step_iv_t']}")
    if "instr_innov_step" in res:
        met = res["instr_innov_step"] <= TARGET_INNOV["instr_per_step"]
        print(f"  instructions per step, innov    {res['instr_innov_step']:7.0f}  tvid_innov_step, one direction, "
              f"beside the pipeline (target {TARGET_INNOV['instr_per_step']}: {'met' if met else 'NOT met'}); "
              f"a bank of {config.get('TVID_INNOV_DIRS_MAX', 4)} directions {res['instr_innov_step_bank']:.0f}; "
              f"measured stack {res['stack_measured']['innov_step']}; text of tvid_innov {res['innov_text']} B")
    if "instr_per_step_steady_innov" in res:
        ti = TARGET_INNOV["instr_per_step"]
        met = {k: "met" if res[k] <= ti else "NOT met" for k in ("instr_innov_on_top", "instr_innov_sparse_on_top")}
        print(f"      as a stage of the pipeline: beside the paper's bank {res['instr_per_step_steady_innov']:.0f} "
              f"({res['instr_innov_on_top']:.0f} on top of the paper's step: {met['instr_innov_on_top']}); alone, "
              f"retrieval every 10th sample, {res['instr_per_step_steady_innov_sparse']:.0f} "
              f"({res['instr_innov_sparse_on_top']:.0f} on top: {met['instr_innov_sparse_on_top']}); measured stack "
              f"{res['stack_measured']['pipeline_step_innov']}, {res['stack_measured']['pipeline_step_innov_sparse']}; "
              f"text of the stage (tvid_pipeline_innov) {res['innov_stage_text']} B")
    if res["instr_detector_scale_free"]:
        print("      scale-free detectors, one tvid_detector_step each (n_s 1500, Kedot trace, in the band): " +
              ", ".join(f"{k.upper()} {v:.0f}"
                        for k, v in res["instr_detector_scale_free"].items()))
    print(f"  instructions, all samples       {res['instr_per_step_all']:7.0f}  mean; worst single step "
          f"{res['instr_step_max']} (+-40: SysTick resolution)")
    print(f"  tvid_pipeline_check             {res['instr_pipeline_check']:7d}  (background task, O(n_s))")
    can_text = objs.get("tvid_can", {}).get("text", 0)
    print(f"  flash: estimation chain text    {core_text:7d}  bytes (common, rls, d2c, detect, pipeline; "
          f"budget {BUDGET['text']}); with the CAN codec {core_text + can_text}")
    print(f"         bus node (tvid_node)     {node_text:7d}  bytes; scale-free detectors (tvid_detect_sf) {sf_text}; "
          f"UD form of the RLS (tvid_rls_ud) {rls_ud_text}; the chain with it {res['lib_core_text_with_ud']} "
          f"(what the float default links and runs; reported, the budget is the paper's chain's)")
    iv_image = core_text + iv_text + can_text
    print(f"         bias-free objects        {iv_image:7d}  bytes (the chain + tvid_iv {iv_text} + the codec "
          f"{can_text}, every function of them; {core_text + iv_text} without the codec)")
    image_map = tdir / "tvid_target_image.map"
    if image_map.exists():  # target_image.c: an IV application with the codec, --gc-sections, options off
        iflash, _ = map_sizes(image_map)
        image_lib = sum(n for (arch, _), n in iflash.items() if arch == "libtvid_f32_lean.a")
        codec = sum(n for (arch, member), n in iflash.items()
                    if arch == "libtvid_f32_lean.a" and member.startswith("tvid_can."))
        res["iv_image_linked"] = image_lib
        res["iv_image_linked_total"] = sum(iflash.values())
        print(f"         bias-free application    {image_lib:7d}  bytes of libtvid linked (tvid_target_image: the IV "
              f"pipeline and every codec function, {codec} of them the codec; the TVID_WITH_ options at 0, "
              f"--gc-sections; target {TARGET_IV['text']}: {'met' if image_lib <= TARGET_IV['text'] else 'NOT met'}); "
              f"the whole image {res['iv_image_linked_total']} with libm, libc and the application")
    print(f"         libtvid, all of it       {lib_text:7d}  bytes (budget {BUDGET['text_all']})")
    print(f"         of it the batch form     {res['run_text']:7d}  bytes (tvid_pipeline_run, for hosts: "
          f"outside the estimation chain)")
    print("      " + ", ".join(f"{n} {o['text']}" for n, o in objs.items()))
    print("      linked whole, with what it pulls in: " +
          ", ".join(f"{k} {v}" for k, v in sorted(by_archive.items())))
    print(f"  RAM: libtvid data + bss         {lib_data + lib_bss:7d}  bytes (no globals with state); linked: "
          + ", ".join(f"{k} {v}" for k, v in sorted(ram_by_archive.items())))
    print(f"  heap                            {'none' if not heap else ', '.join(heap):>7}  (allocator symbols "
          f"referenced by libtvid objects)")
    print(f"  instances (n_s {config.get('TVID_MA_LEN_MAX')}, {config.get('TVID_DETECTORS_MAX')} detectors max): "
          f"tvid_pipeline_t {size['tvid_pipeline_t']}, tvid_rls_t {size['tvid_rls_t']}, "
          f"tvid_detector_t {size['tvid_detector_t']}, output {size['tvid_pipeline_output_t']} bytes; "
          f"tvid_pipeline_t with TVID_DETECTORS_MAX 2: {res['pipeline_t_2_detectors']}")
    if "instr_node_pair" in res:
        print(f"  bus node: instructions per frame pair {res['instr_node_pair']:5.0f}  steady state "
              f"({res['node_steady_pairs']} of {res['node_pairs']} pairs): e frame {res['instr_node_rx_e']:.0f}, "
              f"u frame with pipeline step and burst {res['instr_node_rx_u_burst']:.0f}")
        print(f"      the node's own share (pair - pipeline step) {res['instr_node_own']:.0f} per burst; worst u "
              f"frame {res['instr_node_pair_max_u']}; tvid_node_finish (nothing pending) "
              f"{res['instr_node_finish']}; tvid_node_t {size.get('tvid_node_t')} bytes")
    print(f"  stack, worst call chain         {chains[worst_fn][0]:7d}  bytes ({' > '.join(chains[worst_fn][1])}), "
          f"budget {BUDGET['stack']}")
    for f in ("tvid_pipeline_step", "tvid_pipeline_step_ft", "tvid_pipeline_init", "tvid_pipeline_check", "tvid_rls_step", "tvid_d2c",
              "tvid_detector_step", "tvid_innov_step", "tvid_node_rx", "tvid_node_init", "tvid_node_finish"):
        if f in chains:
            meas = {"tvid_pipeline_step": "pipeline_step", "tvid_pipeline_step_ft": "pipeline_step_iv",
                    "tvid_rls_step": "rls_step", "tvid_d2c": "d2c",
                    "tvid_detector_step": "detector_step", "tvid_pipeline_check": "pipeline_check",
                    "tvid_innov_step": "innov_step",
                    "tvid_pipeline_init": "pipeline_init", "tvid_node_rx": "node_rx",
                    "tvid_node_init": "node_init", "tvid_node_finish": "node_finish"}[f]
            if meas not in res["stack_measured"]:
                continue
            print(f"      {f:28s} static {chains[f][0]:4d}, measured {res['stack_measured'][meas]:4d}")
    if dynamic:
        print(f"  functions with a dynamic frame: {', '.join(dynamic)}")
    if a.json:
        a.json.write_text(json.dumps(res, indent=2) + "\n")
    if a.update_doc:
        doc = a.update_doc.read_text()
        a.update_doc.write_text(cost_table.replace(doc, cost_table.render(res)))
        print(f"target_cost: the cost table of {a.update_doc} rewritten")

    fails = []
    if step > BUDGET["instr_per_step"]:
        fails.append(f"{step:.0f} instructions per step > {BUDGET['instr_per_step']}")
    if core_text > BUDGET["text"]:
        fails.append(f"estimation chain text {core_text} > {BUDGET['text']}")
    if lib_text > BUDGET["text_all"]:
        fails.append(f"library text {lib_text} > {BUDGET['text_all']}")
    if heap:
        fails.append(f"heap: {heap}")
    if chains[worst_fn][0] > BUDGET["stack"]:
        fails.append(f"stack {chains[worst_fn][0]} > {BUDGET['stack']}")
    if dynamic:
        fails.append(f"dynamic stack frames: {dynamic}")
    for meas, f in (("pipeline_step", "tvid_pipeline_step"), ("d2c", "tvid_d2c"), ("rls_step", "tvid_rls_step")):
        if res["stack_measured"][meas] > chains[f][0]:
            fails.append(f"measured stack of {f} {res['stack_measured'][meas]} above its static bound {chains[f][0]}")
    if fails:
        print("target_cost: OVER BUDGET: " + "; ".join(fails))
        return 1
    print("target_cost: within budget (instructions, text, heap, stack)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
