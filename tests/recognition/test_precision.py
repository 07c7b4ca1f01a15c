"""Inference precision follows the CPU: bf16 only where it is native, honouring ISA caps."""

import os
import subprocess
import sys

import pytest
import torch

CODE = ("import torch; from evar.recognition.model import build_recognizer; "
        "from evar.recognition.inference import Predictor; "
        "from evar.recognition.precision import native_bf16; "
        "print(native_bf16(), Predictor(build_recognizer().eval()).bf16)")


def _run(**env):
    result = subprocess.run([sys.executable, "-c", CODE], env=os.environ | env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


def test_a_capped_isa_takes_the_fp32_path():
    assert _run(ATEN_CPU_CAPABILITY="avx2", EVAR_BF16="auto") == ["False", "False"]
    assert _run(ONEDNN_MAX_CPU_ISA="AVX2", EVAR_BF16="auto")[1] == "False"


def test_the_default_follows_the_machine_and_the_override():
    native = bool(torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported())
    detected, default = _run(EVAR_BF16="auto")
    if torch.backends.cpu.get_cpu_capability() == "AVX512":
        assert detected == str(native) and default == str(native)
    assert _run(EVAR_BF16="on", ATEN_CPU_CAPABILITY="avx2")[1] == "True"
    assert _run(EVAR_BF16="off")[1] == "False"


def test_a_bad_override_is_a_config_error(monkeypatch):
    from evar.errors import ConfigError
    from evar.recognition.precision import default_bf16

    monkeypatch.setenv("EVAR_BF16", "maybe")
    with pytest.raises(ConfigError, match="EVAR_BF16='maybe'"):
        default_bf16()


def test_compiled_kernels_are_cached_apart_per_isa(monkeypatch, tmp_path):
    """A capped run's cached kernels crashed an uncapped run that loaded them: each cap gets
    its own directory under torch's default, and a directory of the user's own is kept."""
    from torch._inductor.runtime.cache_dir_utils import default_cache_dir

    from evar.recognition.precision import isa_tag, isolate_kernel_cache

    monkeypatch.delenv("TORCHINDUCTOR_CACHE_DIR", raising=False)
    isolate_kernel_cache()
    assert os.environ["TORCHINDUCTOR_CACHE_DIR"].endswith(f"evar-{isa_tag()}")
    monkeypatch.setenv("TORCHINDUCTOR_CACHE_DIR", default_cache_dir())  # torch's own default
    monkeypatch.setenv("ONEDNN_MAX_CPU_ISA", "AVX2")
    isolate_kernel_cache()
    assert os.environ["TORCHINDUCTOR_CACHE_DIR"].endswith("-onednn-AVX2")
    monkeypatch.setenv("TORCHINDUCTOR_CACHE_DIR", str(tmp_path))
    isolate_kernel_cache()
    assert os.environ["TORCHINDUCTOR_CACHE_DIR"] == str(tmp_path)
