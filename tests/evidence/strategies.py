"""Hypothesis strategies for opinions."""

import torch
from hypothesis import strategies as st

K = 3


@st.composite
def evidence(draw, num_classes: int = K, max_value: float = 1e4) -> torch.Tensor:
    """A float64 evidence vector [K], non-negative, with both tiny and large entries."""
    values = draw(st.lists(st.floats(0.0, max_value, allow_nan=False), min_size=num_classes,
                           max_size=num_classes))
    return torch.tensor(values, dtype=torch.float64)


@st.composite
def opinions(draw, num_classes: int = K) -> tuple[torch.Tensor, torch.Tensor]:
    """A float64 opinion (belief [K], uncertainty []) from evidence."""
    from evar.evidence import opinion

    return tuple(opinion(draw(evidence(num_classes))))


@st.composite
def raw_opinions(draw, num_classes: int = K) -> tuple[torch.Tensor, torch.Tensor]:
    """Any opinion on the simplex, u = 0 and one-hot beliefs included (float64)."""
    weights = draw(st.lists(st.sampled_from([0.0, 0.0, 1e-300, 1e-9, 0.3, 1.0, 7.0]),
                            min_size=num_classes + 1, max_size=num_classes + 1)
                   .filter(lambda w: sum(w) > 0))
    masses = torch.tensor(weights, dtype=torch.float64)
    masses = masses / masses.sum()
    return masses[:-1], masses[-1]
