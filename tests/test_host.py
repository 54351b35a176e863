"""The host processor's identity (algcl/host.py), which keys every cache of a built program and every
probe's verdict: two processors whose instruction sets differ never share a binary."""

import re

import pytest

import algcl
from algcl import device, host
from algcl import program as programs

ZEN5 = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
stepping\t: 1
cpu MHz\t\t: 2596.122
flags\t\t: fpu sse2 avx2 avx512f avx512bw

processor\t: 1
vendor_id\t: AuthenticAMD
cpu MHz\t\t: 2400.000
flags\t\t: fpu sse2
"""


def _with(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


def test_the_identity_follows_what_decides_the_instructions():
    zen5 = host.identity_of(ZEN5, "x86_64")
    assert re.fullmatch("[0-9a-f]{12}", zen5)
    # The same processor, however its text runs: flags in another order, another clock, stepping,
    # or the second processor's lines changed.
    same = [_with(ZEN5, "fpu sse2 avx2 avx512f avx512bw", "avx512bw fpu avx2 sse2 avx512f"),
            _with(ZEN5, "cpu MHz\t\t: 2596.122", "cpu MHz\t\t: 3700.000"),
            _with(ZEN5, "stepping\t: 1", "stepping\t: 2"),
            _with(ZEN5, "flags\t\t: fpu sse2\n", "flags\t\t: fpu\n")]
    assert all(host.identity_of(t, "x86_64") == zen5 for t in same)
    # Another processor: a feature more or less (a VM's "AMD EPYC" of another generation), another
    # family or model, vendor or architecture, or an implementation told to build for another one.
    other = [_with(ZEN5, " avx512f avx512bw", ""), _with(ZEN5, "avx512bw", "avx512bw avx512vnni"),
             _with(ZEN5, "cpu family\t: 26", "cpu family\t: 25"), _with(ZEN5, "model\t\t: 2", "model\t\t: 1"),
             _with(ZEN5, "AuthenticAMD", "GenuineIntel")]
    targets = [{"CL_CONFIG_CPU_TARGET_ARCH": "core-avx2"}, {"CL_CONFIG_CPU_TARGET_ARCH": "corei7"},
               {"POCL_LLVM_CPU_NAME": "znver3"}]
    found = {host.identity_of(t, "x86_64") for t in other} | {host.identity_of(ZEN5, "aarch64"), zen5}
    found |= {host.identity_of(ZEN5, "x86_64", t) for t in targets}
    assert len(found) == len(other) + len(targets) + 2
    assert host.identity_of(ZEN5, "x86_64", {"CL_CONFIG_CPU_TARGET_ARCH": ""}) == zen5  # set empty: unset


def test_the_identity_without_a_cpuinfo_is_still_one(monkeypatch, tmp_path):
    monkeypatch.setattr(host, "CPUINFO", str(tmp_path / "none"))
    host.processor_identity.cache_clear()
    try:
        import os
        import platform

        targets = {k: os.environ.get(k, "") for k in host.TARGET_VARIABLES}
        assert host.processor_identity() == host.identity_of(f"model name : {platform.processor()}",
                                                             platform.machine(), targets)
    finally:
        host.processor_identity.cache_clear()
    assert re.fullmatch("[0-9a-f]{12}", host.identity_of("", "x86_64"))


def test_every_cache_of_a_built_program_and_the_probe_are_per_processor(context, monkeypatch):
    """The host's define in the build options gives another processor another content hash, binary
    key, pyopencl cache key and probe key, for the same program on the same device."""
    import pyopencl.cache

    program = algcl.load("sphere").render_program(device=None)
    real = context.devices[0]
    keys = []
    for identity in ("0123456789ab", "ba9876543210"):
        monkeypatch.setattr(programs, "processor_identity", lambda i=identity: i)
        monkeypatch.setattr(device, "_probe_hashes", {})
        options = program.build_options()
        assert f"-DALGCL_HOST_{identity}" in options
        keys.append((program.key(), programs.binary_key(context, program, options),
                     pyopencl.cache.get_cache_key(real, " ".join(options).encode(), program.text),
                     device.probe_key(real)))
    assert all(a != b for a, b in zip(*keys)), keys


def test_a_process_told_to_build_for_another_processor_has_another_identity(tmp_path):
    import os
    import subprocess
    import sys

    code = "from algcl.program import host_define; print(host_define())"
    env = {k: v for k, v in os.environ.items() if k not in host.TARGET_VARIABLES}
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                           env={**env, **extra}, check=True).stdout
            for extra in ({}, {}, {"CL_CONFIG_CPU_TARGET_ARCH": "corei7"}, {"POCL_LLVM_CPU_NAME": "x86-64"})]
    assert runs[0] == runs[1] and len(set(runs)) == 3


POWER9 = """processor\t: 0
cpu\t\t: POWER9 (architected), altivec supported
clock\t\t: 2200.000000MHz
revision\t: 2.2 (pvr 004e 1202)

processor\t: 1
cpu\t\t: POWER9 (architected), altivec supported
clock\t\t: 2200.000000MHz
revision\t: 2.2 (pvr 004e 1202)

timebase\t: 512000000
platform\t: pSeries
model\t\t: IBM,9009-22A
machine\t\t: CHRP IBM,9009-22A
MMU\t\t: Radix
"""

Z15 = """vendor_id       : IBM/S390
# processors    : 4
bogomips per cpu: 3241.00
max thread id   : 0
features\t: esan3 zarch stfle msa ldisp eimm dfp edat etf3eh highgprs te vx vxd vxe gs vxe2 sort dflt sie
facilities      : 0 1 2 3 4 6 7 8 9 10 12 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 30 31 32 33
processor 0: version = FF,  identification = 0133E8,  machine = 8561
processor 1: version = FF,  identification = 0233E8,  machine = 8561

cpu number      : 0
cpu MHz dynamic : 5200
"""

NEOVERSE_N1 = """processor\t: 0
BogoMIPS\t: 243.75
Features\t: fp asimd evtstrm aes pmull sha1 sha2 crc32 atomics fphp asimdhp cpuid asimdrdm lrcpc dcpop asimddp
CPU implementer\t: 0x41
CPU architecture: 8
CPU variant\t: 0x3
CPU part\t: 0xd0c
CPU revision\t: 1
"""


@pytest.mark.parametrize("text, machine, other", [
    (POWER9, "ppc64le", [("POWER9 (architected)", "POWER10 (architected)"),
                         ("2.2 (pvr 004e 1202)", "1.0 (pvr 0080 0100)")]),
    (Z15, "s390x", [("machine = 8561", "machine = 3931"), (" vxe2 sort", " vxe2 nnpa sort")]),
    (NEOVERSE_N1, "aarch64", [("CPU part\t: 0xd0c", "CPU part\t: 0xd40"), (" asimddp", " asimddp sve")]),
])
def test_other_architectures_tell_their_processors_apart(text, machine, other):
    """POWER (cpu, revision), s390x (the machine type, features) and ARM (part, features): another
    processor of the architecture is another identity; clocks, BogoMIPS and a second processor's
    identification are not part of it."""
    base = host.identity_of(text, machine)
    assert base != host.identity_of("", machine)
    for old, new in other:
        assert host.identity_of(_with(text, old, new), machine) != base, new
    steady = text.replace("2200.000000MHz", "3000.000000MHz").replace("243.75", "250.00")
    steady = steady.replace("0233E8", "0999E8").replace("5200", "4800")
    assert host.identity_of(steady, machine) == base
