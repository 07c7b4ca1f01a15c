import torch

from evar.fileio import FP16_MAX, half_where_it_fits, safetensors_bytes


def test_half_where_it_fits():
    fits = half_where_it_fits(torch.tensor([1.5, -FP16_MAX, 3e-5]))
    assert fits.dtype == torch.float16
    assert fits[:2].tolist() == [1.5, -65504.0] and torch.isfinite(fits).all()
    beyond = torch.tensor([1.5, 9.66e4])  # a BatchNorm running variance seen in training
    assert half_where_it_fits(beyond) is beyond
    counts = torch.tensor([7012])
    assert half_where_it_fits(counts) is counts
    assert half_where_it_fits(torch.zeros(0)).dtype == torch.float32
    assert torch.tensor([FP16_MAX * 1.001]).half().isinf().all()  # what it guards against


def test_atomic_writes_get_the_usual_permissions(tmp_path):
    """mkstemp makes 0600 files; written results get 0666 less the umask, like open()."""
    import os

    from evar.fileio import atomic_write_bytes

    plain = tmp_path / "plain.txt"
    plain.write_bytes(b"x")
    written = atomic_write_bytes(tmp_path / "atomic.txt", b"x")
    assert os.stat(written).st_mode & 0o777 == os.stat(plain).st_mode & 0o777


def test_safetensors_bytes_are_the_same_for_the_same_contents(tmp_path):
    from safetensors import safe_open

    tensors = {"b": torch.arange(3, dtype=torch.float16), "a": torch.ones(2, 2)}
    metadata = {f"key{i}": "é" * i for i in range(12)}
    first = safetensors_bytes(tensors, metadata)
    assert first == safetensors_bytes(dict(reversed(tensors.items())),
                                      dict(reversed(metadata.items())))
    assert int.from_bytes(first[:8], "little") % 8 == 0  # the data stays 8-byte aligned
    path = tmp_path / "x.safetensors"
    path.write_bytes(first)
    with safe_open(str(path), framework="pt") as handle:
        assert handle.metadata() == metadata
        assert all(torch.equal(handle.get_tensor(k), v) for k, v in tensors.items())
