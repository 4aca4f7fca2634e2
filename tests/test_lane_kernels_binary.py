"""The SIMD lane kernels in the built module keep their fused multiply-adds in line.

A closure or helper that LLVM compiles out of line loses the kernel's ``#[target_feature]``: its
``Real::mul_add`` in lanes then becomes a call of the software ``fma``, one per lane, and the
kernel runs about twice as slow with the same results (twelfth session, and again in the
sixteenth: a closure around the regressor products' call doubled a Panda batch's
instructions). The results do not show it, so this test reads the machine code of the
extension module: neither a lane kernel (``adaptarm_sim::lanes::period_avx2``,
``adaptarm_sim::lanes_slotine_li::aba_avx2``, ...) nor a function it calls directly may call
``fma`` (directly, or through the module's global offset table as the linker makes it: a
``call *slot(%rip)`` or the slot loaded into a register for ``call *%reg``). The
baseline copies of the same code (for a CPU without the instruction set, never asked for on
one that has it) may.
"""

from __future__ import annotations

import platform
import re
import shutil
import subprocess
import sys
from collections import defaultdict

import pytest

import adaptarm._core as core

TOOLS = all(shutil.which(t) for t in ("objdump", "readelf", "nm"))

# the lane kernels compiled with an instruction set (`#[target_feature]`): the KCO89 lanes'
# period and outputs, the Slotine-Li lanes' step, ABA and products
KERNEL = re.compile(r"^adaptarm_sim::lanes(_slotine_li)?::\w+_(avx2|avx512|fma)$")


def run(*args: str) -> str:
    return subprocess.run(args, check=True, capture_output=True, text=True).stdout


# (the lane kernels are x86-64 code, `#[cfg(target_arch = "x86_64")]`)
@pytest.mark.skipif(not TOOLS or sys.platform != "linux" or platform.machine() != "x86_64", reason="needs objdump, readelf and nm (binutils) on x86-64 Linux")
def test_no_lane_kernel_calls_the_software_fma():
    path = core.__file__
    # the functions by address, by their demangled names
    names: dict[int, str] = {}
    for line in run("nm", "-C", path).splitlines():
        parts = line.split(" ", 2)
        if len(parts) == 3 and parts[0] and parts[1] in ("t", "T", "w", "W"):
            names[int(parts[0], 16)] = parts[2]
    fma = {a for a, n in names.items() if n in ("fma", "fmaf")}
    kernels = {a for a, n in names.items() if KERNEL.match(n)}
    found = {names[a].rsplit("::", 1)[1] for a in kernels}
    assert {"aba_avx2", "products_avx2", "step_avx2", "period_avx2", "outputs_avx2"} <= found, f"lane kernels missing from {path}: found {sorted(found)}"
    assert fma, "no fma symbol to look for"
    # global offset table slots that hold fma's address (`call *slot(%rip)`)
    slots = set()
    for line in run("readelf", "-rW", path).splitlines():
        parts = line.split()
        if len(parts) >= 4 and parts[2] == "R_X86_64_RELATIVE":
            try:
                if int(parts[3], 16) in fma:
                    slots.add(int(parts[0], 16))
            except ValueError:
                pass
    # each function's direct callees, and whether it calls fma
    callees: dict[int, set[int]] = defaultdict(set)
    calls_fma: set[int] = set()
    current = None
    for line in run("objdump", "-d", "--no-show-raw-insn", path).splitlines():
        head = re.match(r"^([0-9a-f]+) <.+>:$", line)
        if head:
            current = int(head.group(1), 16)
            continue
        if current is None:
            continue
        direct = re.search(r"\bcall\w*\s+([0-9a-f]+) <", line)
        if direct:
            target = int(direct.group(1), 16)
            callees[current].add(target)
            if target in fma:
                calls_fma.add(current)
        # (a call through the slot, or its load into a register for `call *%reg`)
        via = re.search(r"\(%rip\).*# ([0-9a-f]+) <", line)
        if via and int(via.group(1), 16) in slots:
            calls_fma.add(current)
    bad = sorted({names[k] for k in kernels if k in calls_fma} | {f"{names[c] if c in names else hex(c)} (called by {names[k]})" for k in kernels for c in callees[k] if c in calls_fma})
    assert not bad, f"the software fma is called from the lane kernels: {bad[:6]}"
