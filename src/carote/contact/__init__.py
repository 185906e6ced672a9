"""Flipper-contact classification from the momentum-observer residual (thesis 4.2-4.3).

Windows of a residual channel (:func:`window_residual`) become wavelet-packet features
(:func:`wavelet_packet_features`, eq. 4.7), the Feature Generating Machine selects among them
(:func:`fit_fgm`, :class:`FGMSelector`, eq. 4.9) and an RBF SVM classifies the selection
(:func:`fgm_rbf_svm`). Baselines: :class:`WindowThresholdClassifier`, :func:`l1_rbf_svm`. Online:
:class:`ContactDetector`, built from a trained :class:`ContactModel` (:func:`load_model`; the
shipped one by default; trained by ``carote contact train``, :mod:`carote.contact.training`);
event scores :func:`event_metrics`. Test data: :func:`synthetic_residual`. Algorithm 1's sweep:
:func:`episode_window_set`, :func:`window_extra_features`, :func:`thesis_split` /
:func:`honest_split`, :func:`run_cell`.
Needs the ``contact`` extra (PyWavelets, scikit-learn).
"""

from carote.contact.dataset_windows import WindowSet, episode_window_set
from carote.contact.errors import ContactError, ContactInputError, WaveletDepthError
from carote.contact.event_metrics import (
    ChannelEvents,
    EventMetrics,
    channel_events,
    contact_intervals,
    event_metrics,
)
from carote.contact.extra_features import extra_feature_names, window_extra_features
from carote.contact.fgm import FGMResult, fit_fgm, worst_case_subset
from carote.contact.fgm_selector import FGMSelector
from carote.contact.group_lasso import (
    GroupLassoSolution,
    prox_squared_group_norm,
    solve_squared_group_lasso,
)
from carote.contact.model_file import (
    ContactModel,
    FeatureSettings,
    ModelFileError,
    default_model_path,
    load_model,
    save_model,
)
from carote.contact.online import (
    ContactDetector,
    DetectorOutput,
    ExtraFeatureMap,
    RBFSVMScorer,
    block_mean,
    calibrate_logistic,
)
from carote.contact.pipelines import fgm_rbf_svm, l1_rbf_svm
from carote.contact.protocols import ProtocolSplit, honest_split, thesis_split, window_metrics
from carote.contact.sweep import SweepBudget, SweepGrid, run_cell
from carote.contact.synthetic import SyntheticResidual, synthetic_residual
from carote.contact.wavelet_packets import (
    WaveletPacketLayout,
    packet_cascade,
    wavelet_packet_features,
    wavelet_packet_features_reference,
    wavelet_packet_layout,
)
from carote.contact.wavelet_tree import (
    WaveletLeaf,
    coefficients_per_leaf,
    frequency_index,
    gray_code,
    leaf_nodes,
    max_useful_height,
)
from carote.contact.window_threshold import WindowThresholdClassifier, window_statistic
from carote.contact.windows import ResidualWindows, window_residual

__all__ = [
    "ChannelEvents",
    "ContactDetector",
    "ContactError",
    "ContactInputError",
    "ContactModel",
    "DetectorOutput",
    "EventMetrics",
    "ExtraFeatureMap",
    "FGMResult",
    "FGMSelector",
    "FeatureSettings",
    "GroupLassoSolution",
    "ModelFileError",
    "ProtocolSplit",
    "RBFSVMScorer",
    "ResidualWindows",
    "SweepBudget",
    "SweepGrid",
    "SyntheticResidual",
    "WaveletDepthError",
    "WaveletLeaf",
    "WaveletPacketLayout",
    "WindowSet",
    "WindowThresholdClassifier",
    "block_mean",
    "calibrate_logistic",
    "channel_events",
    "coefficients_per_leaf",
    "contact_intervals",
    "default_model_path",
    "episode_window_set",
    "event_metrics",
    "extra_feature_names",
    "fgm_rbf_svm",
    "fit_fgm",
    "frequency_index",
    "gray_code",
    "honest_split",
    "l1_rbf_svm",
    "leaf_nodes",
    "load_model",
    "max_useful_height",
    "packet_cascade",
    "prox_squared_group_norm",
    "run_cell",
    "save_model",
    "solve_squared_group_lasso",
    "synthetic_residual",
    "thesis_split",
    "wavelet_packet_features",
    "wavelet_packet_features_reference",
    "wavelet_packet_layout",
    "window_extra_features",
    "window_metrics",
    "window_residual",
    "window_statistic",
    "worst_case_subset",
]
