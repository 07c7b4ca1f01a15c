"""Pure evidential math on torch tensors: opinions, fusion rules, the EDL loss.

Conventions: classes are the last axis (K); any leading batch shape is allowed; uncertainties
have the batch shape (no trailing K axis). A step axis T, where present, is the first axis.
"""

from evar.evidence.fusion import (
    DEFAULT_FUSIONS,
    FUSION_RULES,
    FusionRule,
    RunningFusion,
    bind_fusion,
    check_discount,
    check_evidence_map,
    discount,
    ds_combine,
    evidence_map,
    fold_steps,
    fuse,
    fusion_rule,
    register_fusion,
)
from evar.evidence.loss import (
    EDL_ACTIVATIONS,
    EDL_FITS,
    edl_loss,
    evidence_from_logits,
    kl_to_prior,
)
from evar.evidence.opinion import (
    Opinion,
    answers,
    opinion,
    projected_probability,
    vacuous_opinion,
)

__all__ = [
    "DEFAULT_FUSIONS",
    "EDL_ACTIVATIONS",
    "EDL_FITS",
    "FUSION_RULES",
    "FusionRule",
    "Opinion",
    "RunningFusion",
    "answers",
    "bind_fusion",
    "check_discount",
    "check_evidence_map",
    "discount",
    "ds_combine",
    "edl_loss",
    "evidence_from_logits",
    "evidence_map",
    "fold_steps",
    "fuse",
    "fusion_rule",
    "kl_to_prior",
    "opinion",
    "projected_probability",
    "register_fusion",
    "vacuous_opinion",
]
