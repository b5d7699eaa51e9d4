"""The clothing-state classifier (paper Sec. III-A-3): one scikit-learn SVC per fold on `clothing_features`.

``ClothingStateClassifier.is_correct(mask, fold)`` says whether the garment in ``mask`` is in the
correct state after ``fold``. Each fold's model is ``StandardScaler -> SVC(rbf)``, trained on masks
rendered after correct and deliberately wrong folds (`state_renders`). Saved with joblib, as
scikit-learn recommends; the shipped model (`DEFAULT_MODEL`) is trained by `lerobot-fold-classifier train`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import joblib
import numpy as np
from sklearn.model_selection import GridSearchCV, GroupKFold
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from lerobot_fold.classify.features import N_FEATURES, clothing_features
from lerobot_fold.classify.state_renders import FOLDS

DEFAULT_MODEL = Path(__file__).parent / "models" / "clothing_state_svc.joblib"


@dataclass(frozen=True)
class SVCConfig:
    """Args:
    C, gamma, kernel: `sklearn.svm.SVC`'s (used as given when ``search`` is off).
    class_weight: balanced, as wrong states outnumber correct ones.
    search: choose C and gamma per fold by grouped cross-validation (groups: the sessions' seeds, so a
        garment session is never split between training and validation).
    C_grid, gamma_grid, cv_folds: the search grid and its number of folds.
    """

    C: float = 10.0
    gamma: str | float = "scale"
    kernel: str = "rbf"
    class_weight: str | None = "balanced"
    search: bool = False
    C_grid: tuple[float, ...] = (0.3, 1.0, 3.0, 10.0, 30.0)
    gamma_grid: tuple[float, ...] = (0.003, 0.01, 0.03, 0.1)
    cv_folds: int = 4


class ClothingStateClassifier:
    """Per-fold binary SVCs on the 67 clothing features."""

    def __init__(self, models: dict[str, Pipeline], config: SVCConfig = SVCConfig(), meta: dict | None = None):
        self.models, self.config, self.meta = models, config, meta or {}

    @classmethod
    def fit(cls, features: np.ndarray, folds: np.ndarray, labels: np.ndarray, config: SVCConfig = SVCConfig(),
            meta: dict | None = None, groups: np.ndarray | None = None) -> "ClothingStateClassifier":
        """Train one SVC per fold from features (N x 67), the fold each sample follows, and correct/wrong labels.

        ``groups`` (e.g. the session seed per sample) enables the grouped hyper-parameter search.
        """
        X = _require_features(features)
        folds, labels = np.asarray(folds), np.asarray(labels, bool)
        if not (len(folds) == len(labels) == len(X)):
            raise ValueError(f"features ({len(X)}), folds ({len(folds)}) and labels ({len(labels)}) differ in length")
        models, chosen = {}, {}
        for fold in FOLDS:
            sel = folds == fold
            if sel.sum() == 0:
                continue
            y = labels[sel]
            if y.all() or not y.any():
                raise ValueError(f"{fold}: the training data holds only {'correct' if y.all() else 'wrong'} states; "
                                 "an SVC needs both (render wrong folds too)")
            svc = SVC(C=config.C, gamma=config.gamma, kernel=config.kernel, class_weight=config.class_weight)
            pipe = make_pipeline(StandardScaler(), svc)
            if config.search and groups is not None and len(np.unique(np.asarray(groups)[sel])) >= config.cv_folds:
                grid = {"svc__C": list(config.C_grid), "svc__gamma": list(config.gamma_grid)}
                search = GridSearchCV(pipe, grid, cv=GroupKFold(config.cv_folds), scoring="balanced_accuracy")
                search.fit(X[sel], y, groups=np.asarray(groups)[sel])
                pipe = search.best_estimator_
                chosen[fold] = {"C": search.best_params_["svc__C"], "gamma": search.best_params_["svc__gamma"],
                                "cv_balanced_accuracy": float(search.best_score_)}
            else:
                pipe.fit(X[sel], y)
            models[fold] = pipe
        meta = dict(meta or {})
        if chosen:
            meta["search"] = chosen
        return cls(models, config, meta)

    def predict(self, features: np.ndarray, folds: np.ndarray) -> np.ndarray:
        """Correct (True) or wrong per sample, each with its own fold's model."""
        X, folds = _require_features(features), np.asarray(folds)
        out = np.zeros(len(X), bool)
        for fold in np.unique(folds):
            out[folds == fold] = self._model(str(fold)).predict(X[folds == fold])
        return out

    def is_correct(self, mask: np.ndarray, fold: str) -> bool:
        """Whether the garment in ``mask`` (H x W bool) is in the correct state after ``fold``."""
        return bool(self._model(fold).predict(clothing_features(mask)[None])[0])

    def _model(self, fold: str) -> Pipeline:
        if fold not in self.models:
            raise ValueError(f"no model for fold={fold!r}; this classifier knows {sorted(self.models)}")
        return self.models[fold]

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        joblib.dump({"models": self.models, "config": asdict(self.config), "meta": self.meta,
                     "n_features": N_FEATURES}, path)
        path.with_suffix(".json").write_text(json.dumps({"config": asdict(self.config), **self.meta}, indent=2) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path | None = None) -> "ClothingStateClassifier":
        """Load a saved classifier; ``None`` loads the shipped one."""
        path = Path(path) if path is not None else DEFAULT_MODEL
        if not path.is_file():
            raise FileNotFoundError(f"no clothing-state classifier at {path}; train one with "
                                    "`lerobot-fold-classifier train --output=PATH`")
        blob = joblib.load(path)
        if blob.get("n_features") != N_FEATURES:
            raise ValueError(f"{path} was trained on {blob.get('n_features')} features, this version computes "
                             f"{N_FEATURES}; retrain it with `lerobot-fold-classifier train`")
        return cls(blob["models"], SVCConfig(**blob["config"]), blob.get("meta", {}))


def _require_features(features: np.ndarray) -> np.ndarray:
    X = np.asarray(features, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != N_FEATURES:
        raise ValueError(f"features must be N x {N_FEATURES} (clothing_features per mask), got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("features contain NaN or inf: an empty or broken mask reached the classifier")
    return X
