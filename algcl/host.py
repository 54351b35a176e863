"""The processor this process runs on, as the caches of built programs must tell it apart.

A CPU device's program is machine code for the processor it was built on. Its name does not say
which one: a virtual machine's is often just "AMD EPYC", across generations with and without
AVX-512. A cache folder that two machines share (a network home folder, a copied image) would then
hand one processor's code, or a probe's verdict, to another. `processor_identity` hashes what sets
the instructions a compiler may use: the vendor, family and model, the feature flags, and the
variables with which an implementation is told to build for another processor (`TARGET_VARIABLES`).
`algcl.program` builds every program with it as a define (``ALGCL_HOST``). Every cache of a built
program is therefore per processor: pyopencl's, algcl's binaries and the implementation's own all
hash the build options. So are the probe's results (`algcl.device.probe_key`), which hash the
probe program.
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import re

CPUINFO = "/proc/cpuinfo"
# The variables that make an OpenCL implementation build for another processor than the host's:
# Intel's CPU runtime's instruction set (corei7, core-avx2, skx, ...) and PoCL's target CPU (5.0+).
TARGET_VARIABLES = ("CL_CONFIG_CPU_TARGET_ARCH", "POCL_LLVM_CPU_NAME")
# The /proc/cpuinfo fields that decide the instructions a processor runs, the first of each name in
# the file: x86's, ARM's, POWER's (cpu, revision; model and platform name the machine), s390x's
# (features, facilities; `_S390_MACHINE` reads the machine type from the "processor N:" lines) and
# RISC-V's.
IDENTITY_FIELDS = ("vendor_id", "cpu family", "model", "model name", "flags", "Features", "CPU implementer",
                   "CPU architecture", "CPU variant", "CPU part", "cpu", "revision", "platform", "features",
                   "facilities", "machine", "isa", "uarch", "mvendorid", "marchid", "mimpid")
# The fields whose words count as a set.
SET_FIELDS = ("flags", "Features", "features", "facilities", "isa")
_S390_MACHINE = re.compile(r"^processor \d+:.*\bmachine\s*=\s*(\w+)")


def identity_of(cpuinfo: str, machine: str, targets: dict[str, str] | None = None) -> str:
    """The identity of the processor that *cpuinfo* (the text of /proc/cpuinfo; empty where there is
    none) describes, on the architecture *machine*, with the `TARGET_VARIABLES` set in *targets*:
    12 hexadecimal digits. Feature flags count as a set, whatever their order.

    >>> identity_of("vendor_id : AuthenticAMD\\nflags : sse2 avx2\\n", "x86_64") == identity_of(
    ...     "vendor_id : AuthenticAMD\\nflags : avx2 sse2\\n\\nprocessor : 1\\nflags : sse2\\n", "x86_64")
    True
    >>> identity_of("flags : sse2 avx2\\n", "x86_64") == identity_of("flags : sse2 avx2 avx512f\\n", "x86_64")
    False
    >>> identity_of("", "x86_64") == identity_of("", "x86_64", {"CL_CONFIG_CPU_TARGET_ARCH": "corei7"})
    False
    """
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        found = _S390_MACHINE.match(line)
        name, sep, value = ("machine", "=", found.group(1)) if found else line.partition(":")
        name = name.strip()
        if sep and name in IDENTITY_FIELDS and name not in fields:
            words = value.split()
            fields[name] = " ".join(sorted(set(words)) if name in SET_FIELDS else words)
    targets = targets or {}
    text = "\n".join([machine, *(f"{k}={fields[k]}" for k in IDENTITY_FIELDS if k in fields),
                      *(f"{k}={targets[k]}" for k in TARGET_VARIABLES if targets.get(k))])
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@functools.cache
def processor_identity() -> str:
    """This machine's `identity_of`: /proc/cpuinfo's where there is one, else the architecture and
    `platform.processor`'s name; with the environment's `TARGET_VARIABLES` (read once a process, as
    the implementations read them).

    >>> len(processor_identity())
    12
    """
    try:
        with open(CPUINFO) as f:
            cpuinfo = f.read()
    except OSError:
        cpuinfo = f"model name : {platform.processor()}"
    return identity_of(cpuinfo, platform.machine(), {k: os.environ.get(k, "") for k in TARGET_VARIABLES})
