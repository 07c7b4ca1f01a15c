"""Which precision inference runs at: bf16 autocast only where the CPU computes bf16 natively.

On a CPU with AMX or AVX512-BF16, channels_last + bf16 autocast is 2-4x faster than fp32; on
one without (AVX2, or AVX-512F alone) bf16 is emulated and runs ~3x *slower* than fp32. The
detection honours the caps that torch and oneDNN honour (``ATEN_CPU_CAPABILITY``,
``ONEDNN_MAX_CPU_ISA``), so a capped run takes the fp32 path as a CPU without bf16 would;
``$EVAR_BF16`` (``auto``, ``on``, ``off``) overrides it.
"""

from __future__ import annotations

import os

import torch

from evar.errors import ConfigError

PRECISION_ENV = "EVAR_BF16"
_BELOW_BF16 = ("SSE41", "AVX", "AVX2", "AVX2_VNNI", "AVX2_VNNI_2", "AVX512_CORE",
               "AVX512_CORE_VNNI")
"""oneDNN ISA caps under which it has no native bf16 kernels."""


def native_bf16() -> bool:
    """Whether this CPU, as torch and oneDNN are allowed to use it, has native bf16 (AMX or
    AVX512-BF16)."""
    if torch.backends.cpu.get_cpu_capability() != "AVX512":  # capped, or not x86-512
        return False
    if os.environ.get("ONEDNN_MAX_CPU_ISA", "").strip().upper() in _BELOW_BF16:
        return False
    return bool(torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported())


def default_bf16() -> bool:
    """bf16 autocast for inference: ``$EVAR_BF16`` if set to ``on``/``off``, else (``auto``)
    :func:`native_bf16`."""
    mode = os.environ.get(PRECISION_ENV, "auto").strip().lower()
    if mode not in ("auto", "on", "off"):
        raise ConfigError(f"{PRECISION_ENV}={mode!r}: expected auto, on or off")
    return native_bf16() if mode == "auto" else mode == "on"


def default_bf16_on(device: torch.device) -> bool:
    """:func:`default_bf16` on the CPU; on a CUDA GPU, whether it computes bf16."""
    return torch.cuda.is_bf16_supported() if device.type == "cuda" else default_bf16()


def isa_tag() -> str:
    """The instruction sets torch and oneDNN may use here, e.g. ``AVX512`` or
    ``AVX2-onednn-AVX2`` (a name for caches of compiled kernels)."""
    tag = torch.backends.cpu.get_cpu_capability()
    onednn = os.environ.get("ONEDNN_MAX_CPU_ISA", "").strip().upper()
    return f"{tag}-onednn-{onednn}" if onednn else tag


def isolate_kernel_cache() -> None:
    """Keep ``torch.compile``'s cached kernels apart per instruction-set cap (under
    Inductor's default directory, ``evar-<isa_tag()>``): kernels cached by a run under
    ``ATEN_CPU_CAPABILITY=avx2`` corrupted the heap of a later uncapped run that loaded them.
    A ``$TORCHINDUCTOR_CACHE_DIR`` of the user's own is left alone (torch sets the variable
    to its default on import; that default is replaced)."""
    from torch._inductor.runtime.cache_dir_utils import default_cache_dir

    default = os.path.abspath(default_cache_dir())
    current = os.environ.get("TORCHINDUCTOR_CACHE_DIR")
    if current is None or os.path.abspath(current) == default:
        os.environ["TORCHINDUCTOR_CACHE_DIR"] = os.path.join(default, f"evar-{isa_tag()}")

