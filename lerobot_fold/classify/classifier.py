"""The clothing-state classifier (paper Sec. III-A-3): one scikit-learn SVC per fold on the garment's
top-down mask.

``ClothingStateClassifier.is_correct(mask, fold, view)`` says whether the garment in ``mask`` is in
the correct state after ``fold``. The camera's mask is first warped into the board's frame
(`board_frame.mask_in_board_frame`); its features are the paper's `clothing_features` plus the
board-region features (`board_frame.state_features`). Each fold's model is ``StandardScaler ->
board-feature weighting -> SVC(rbf)``, trained on masks rendered after correct and deliberately wrong
folds (`lerobot_fold.renders.clothing_states`). Saved with joblib, as scikit-learn recommends;
the shipped model
(`DEFAULT_MODEL`) is trained by `lerobot-fold-classifier train`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import joblib
import numpy as np
from sklearn.model_selection import GridSearchCV, GroupKFold
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import FunctionTransformer, StandardScaler
from sklearn.svm import SVC

from lerobot_fold.classify.board_frame import (
    BOARD_FEATURES,
    N_STATE_FEATURES,
    BoardFrameGrid,
    BoardView,
    mask_in_board_frame,
    state_features,
)
from lerobot_fold.geometry.tasks import TASKS
from lerobot_fold.perception.images import require_mask
from lerobot_fold.utils.validation import (
    require_choice,
    require_instance,
    require_integer,
    require_non_negative,
    require_nonempty,
    require_positive,
)

DEFAULT_MODEL = Path(__file__).parent / "models" / "clothing_state_svc.joblib"
# `sklearn.svm.SVC`'s but "precomputed": the pipeline passes features
KERNELS = ("linear", "poly", "rbf", "sigmoid")
GAMMAS = ("scale", "auto")  # or a number > 0


@dataclass(frozen=True)
class SVCConfig:
    """Args:
    C, gamma, kernel: `sklearn.svm.SVC`'s (used as given when ``search`` is off).
    class_weight: balanced, as wrong states outnumber correct ones.
    board_weight: the board-region features' scale after standardisation, against 1 for each of the
        paper's 67 (eight features among 75 would barely move an RBF kernel's distances otherwise).
    search: choose C, gamma and board_weight per fold by grouped cross-validation (groups: the
        sessions' seeds, so a garment session is never split between training and validation).
    C_grid, gamma_grid, board_weight_grid, cv_folds: the search grid and its number of folds.
    """

    C: float = 10.0
    gamma: str | float = "scale"
    kernel: str = "rbf"
    class_weight: str | None = "balanced"
    board_weight: float = 4.0
    search: bool = False
    C_grid: tuple[float, ...] = (0.3, 1.0, 3.0, 10.0, 30.0)
    gamma_grid: tuple[float, ...] = (0.003, 0.01, 0.03, 0.1)
    board_weight_grid: tuple[float, ...] = (1.0, 2.0, 4.0, 6.0)
    cv_folds: int = 4

    def __post_init__(self):
        owner = "SVCConfig"
        require_positive(owner, C=self.C)
        if isinstance(self.gamma, str):
            if self.gamma not in GAMMAS:
                raise ValueError(
                    f"{owner}.gamma={self.gamma!r} is not one of {', '.join(GAMMAS)} or a number > 0"
                )
        else:
            require_positive(owner, gamma=self.gamma)
        require_choice(f"{owner}.kernel", self.kernel, KERNELS)
        require_choice(f"{owner}.class_weight", self.class_weight, ("balanced", None))
        require_non_negative(owner, board_weight=self.board_weight)
        require_nonempty(
            owner, C_grid=self.C_grid, gamma_grid=self.gamma_grid, board_weight_grid=self.board_weight_grid
        )
        require_positive(owner, **{f"C_grid[{k}]": c for k, c in enumerate(self.C_grid)})
        require_positive(owner, **{f"gamma_grid[{k}]": g for k, g in enumerate(self.gamma_grid)})
        require_non_negative(
            owner, **{f"board_weight_grid[{k}]": w for k, w in enumerate(self.board_weight_grid)}
        )
        require_integer(owner, 2, cv_folds=self.cv_folds)  # GroupKFold splits in two at least
        if not isinstance(self.search, (bool, np.bool_)):
            raise ValueError(f"{owner}.search={self.search!r} must be True or False")


def weigh_columns(X: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Scale each feature column (the pipeline's weighting step)."""
    X, weights = np.asarray(X), np.asarray(weights)
    if X.ndim != 2 or weights.shape != X.shape[1:]:
        raise ValueError(
            f"weigh_columns: weights has shape {weights.shape}, must be one per column of X {X.shape}"
        )
    if not np.all(np.isfinite(weights)):
        raise ValueError("weigh_columns: weights contains NaN or inf")
    return X * weights


def feature_weights(board_weight: float) -> np.ndarray:
    """1 per paper feature, ``board_weight`` per board-region feature (N_STATE_FEATURES)."""
    require_non_negative("feature_weights", board_weight=board_weight)
    w = np.ones(N_STATE_FEATURES)
    w[N_STATE_FEATURES - len(BOARD_FEATURES) :] = board_weight
    return w


def make_model(config: "SVCConfig") -> Pipeline:
    """One fold's ``StandardScaler -> board-feature weighting -> SVC`` pipeline."""
    require_instance("make_model config", config, SVCConfig)
    weigh = FunctionTransformer(weigh_columns, kw_args={"weights": feature_weights(config.board_weight)})
    return make_pipeline(
        StandardScaler(),
        weigh,
        SVC(C=config.C, gamma=config.gamma, kernel=config.kernel, class_weight=config.class_weight),
    )


class ClothingStateClassifier:
    """Per-fold binary SVCs on the 75 state features of a garment's top-down mask (on ``grid``)."""

    def __init__(
        self,
        models: dict[str, Pipeline],
        config: SVCConfig = SVCConfig(),
        meta: dict | None = None,
        grid: BoardFrameGrid = BoardFrameGrid(),
    ):
        owner = "ClothingStateClassifier"
        require_instance(f"{owner} models", models, dict)
        unknown = sorted(set(models) - set(TASKS))
        if unknown:
            raise ValueError(f"{owner} models are for folds {unknown}, not among {', '.join(TASKS)}")
        require_instance(f"{owner} config", config, SVCConfig)
        require_instance(f"{owner} meta", meta or {}, dict)
        require_instance(f"{owner} grid", grid, BoardFrameGrid)
        self.models, self.config, self.meta, self.grid = models, config, meta or {}, grid

    @classmethod
    def fit(
        cls,
        features: np.ndarray,
        folds: np.ndarray,
        labels: np.ndarray,
        config: SVCConfig = SVCConfig(),
        meta: dict | None = None,
        groups: np.ndarray | None = None,
    ) -> "ClothingStateClassifier":
        """Train one SVC per fold from `state_features` (N x 75), the fold each sample follows, and
        correct/wrong labels.

        ``groups`` (e.g. the session seed per sample) enables the grouped hyper-parameter search.
        """
        require_instance("ClothingStateClassifier.fit config", config, SVCConfig)
        X = _require_features(features)
        if len(X) == 0:
            raise ValueError("ClothingStateClassifier.fit features hold no sample: nothing to train on")
        folds, labels = np.asarray(folds), np.asarray(labels, bool)
        if not (len(folds) == len(labels) == len(X)):
            raise ValueError(
                f"features ({len(X)}), folds ({len(folds)}) and labels ({len(labels)}) differ in length"
            )
        unknown = sorted(set(folds.tolist()) - set(TASKS))
        if unknown:
            raise ValueError(
                f"ClothingStateClassifier.fit folds hold {unknown}, not one of {', '.join(TASKS)}"
            )
        if groups is not None and len(groups) != len(X):
            raise ValueError(
                f"ClothingStateClassifier.fit groups ({len(groups)}) and features ({len(X)}) differ"
            )
        models, chosen = {}, {}
        for fold in TASKS:
            sel = folds == fold
            if sel.sum() == 0:
                continue
            y = labels[sel]
            if y.all() or not y.any():
                raise ValueError(
                    f"{fold}: the training data holds only {'correct' if y.all() else 'wrong'} states; "
                    "an SVC needs both (render wrong folds too)"
                )
            pipe = make_model(config)
            if (
                config.search
                and groups is not None
                and len(np.unique(np.asarray(groups)[sel])) >= config.cv_folds
            ):
                grid = {
                    "svc__C": list(config.C_grid),
                    "svc__gamma": list(config.gamma_grid),
                    "functiontransformer__kw_args": [
                        {"weights": feature_weights(w)} for w in config.board_weight_grid
                    ],
                }
                search = GridSearchCV(pipe, grid, cv=GroupKFold(config.cv_folds), scoring="balanced_accuracy")
                search.fit(X[sel], y, groups=np.asarray(groups)[sel])
                pipe = search.best_estimator_
                best = search.best_params_
                chosen[fold] = {
                    "C": best["svc__C"],
                    "gamma": best["svc__gamma"],
                    "board_weight": float(best["functiontransformer__kw_args"]["weights"][-1]),
                    "cv_balanced_accuracy": float(search.best_score_),
                }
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
        if folds.shape != (len(X),):
            raise ValueError(
                f"ClothingStateClassifier.predict folds has shape {folds.shape}, must be one per row of "
                f"features ({len(X)})"
            )
        out = np.zeros(len(X), bool)
        for fold in np.unique(folds):
            out[folds == fold] = self._model(str(fold)).predict(X[folds == fold])
        return out

    def is_correct(self, mask: np.ndarray, fold: str, view: BoardView | None = None) -> bool:
        """Whether the garment in ``mask`` is in the correct state after ``fold``.

        ``mask``: the camera's garment mask (H x W bool, `perception.garment_mask`) with ``view``, how
        that camera sees the board (intrinsics and ``T_cam_board`` from board tracking); or, with
        ``view=None``, a mask already in the board's frame (`mask_in_board_frame`, ``grid.shape``).
        """
        top = mask_in_board_frame(mask, view, self.grid) if view is not None else require_mask(mask, "mask")
        if top.shape != self.grid.shape:
            raise ValueError(
                f"mask has shape {top.shape} but no view was given: pass view=BoardView(intrinsics, "
                f"T_cam_board) for a camera's mask, or a board-frame mask of shape {self.grid.shape}"
            )
        return bool(self._model(fold).predict(state_features(top, self.grid)[None])[0])

    def _model(self, fold: str) -> Pipeline:
        if fold not in self.models:
            raise ValueError(f"no model for fold={fold!r}; this classifier knows {sorted(self.models)}")
        return self.models[fold]

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".{path.name}.partial")  # a run stopped mid-write leaves no model
        joblib.dump(
            {
                "models": self.models,
                "config": asdict(self.config),
                "meta": self.meta,
                "n_features": N_STATE_FEATURES,
                "grid": asdict(self.grid),
            },
            partial,
        )
        partial.replace(path)
        path.with_suffix(".json").write_text(
            json.dumps({"config": asdict(self.config), "grid": asdict(self.grid), **self.meta}, indent=2)
            + "\n"
        )
        return path

    @classmethod
    def load(cls, path: str | Path | None = None) -> "ClothingStateClassifier":
        """Load a saved classifier; ``None`` loads the shipped one."""
        path = Path(path) if path is not None else DEFAULT_MODEL
        if not path.is_file():
            raise FileNotFoundError(
                f"no clothing-state classifier at {path}; train one with "
                "`lerobot-fold-classifier train --output=PATH`"
            )
        try:
            blob = joblib.load(path)
        except Exception as exc:  # unpickling garbage raises whatever the bytes happen to trigger
            raise ValueError(
                f"{path} is not a saved clothing-state classifier ({type(exc).__name__}: {exc}); "
                "train one with `lerobot-fold-classifier train --output=PATH`"
            ) from None
        if not isinstance(blob, dict) or not {"models", "config", "grid"} <= set(blob):
            raise ValueError(
                f"{path} holds a {type(blob).__name__}, not a saved clothing-state classifier; "
                "train one with `lerobot-fold-classifier train --output=PATH`"
            )
        if blob.get("n_features") != N_STATE_FEATURES:
            raise ValueError(
                f"{path} was trained on {blob.get('n_features')} features, this version computes "
                f"{N_STATE_FEATURES}; retrain it with `lerobot-fold-classifier train`"
            )
        grid = BoardFrameGrid(**{k: tuple(v) if isinstance(v, list) else v for k, v in blob["grid"].items()})
        return cls(blob["models"], SVCConfig(**blob["config"]), blob.get("meta", {}), grid)


def _require_features(features: np.ndarray) -> np.ndarray:
    X = np.asarray(features, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != N_STATE_FEATURES:
        raise ValueError(
            f"features must be N x {N_STATE_FEATURES} (board_frame.state_features per mask), "
            f"got shape {X.shape}"
        )
    if not np.all(np.isfinite(X)):
        raise ValueError("features contain NaN or inf: an empty or broken mask reached the classifier")
    return X
