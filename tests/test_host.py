"""The host processor's identity (algcl/host.py), which keys every cache of a built program and every
probe's verdict: two processors whose instruction sets differ never share a binary."""

import re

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
        assert re.fullmatch("[0-9a-f]{12}", host.processor_identity())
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
