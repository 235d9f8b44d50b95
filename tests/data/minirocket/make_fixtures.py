"""Write reference.npz: the authors' multivariate MiniRocket on small seeded inputs.

The reference is angus924/minirocket, code/minirocket_multivariate.py (commit 0b1c245), the
published algorithm's own code; it needs only numpy and numba. Run it with that file's path:

    python tests/data/minirocket/make_fixtures.py PATH/TO/minirocket_multivariate.py

The authors' fit draws from NumPy's global RNG (and from numba's, seeded inside the same
compiled code the way sktime seeds it); this script seeds both with SEED as sktime does, so
that tests/models/test_timeseries.py can check sktime's transform (ours) against it for the
same inputs and seed: same dilations, features per dilation, channel combinations, biases
and features.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
from numba import njit

SEED = 7
NUM_FEATURES = 840


@njit(cache=False)
def _seed_numba(seed: int) -> None:
    np.random.seed(seed)


def main(reference: str) -> None:
    spec = importlib.util.spec_from_file_location("minirocket_multivariate", reference)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(12, 3, 40)).astype(np.float32)
    X[:, 1] = np.cumsum(X[:, 1], axis=1)  # one smooth channel, so biases spread
    np.random.seed(SEED)
    _seed_numba(SEED)
    params = mod.fit(X, num_features=NUM_FEATURES)
    features = mod.transform(X, params)
    names = ("num_channels_per_combination", "channel_indices", "dilations", "num_features_per_dilation", "biases")
    out = Path(__file__).with_name("reference.npz")
    np.savez_compressed(
        out, X=X, seed=SEED, num_features=NUM_FEATURES, features=features, **dict(zip(names, params, strict=True))
    )
    print(f"wrote {out}: features {features.shape}")


if __name__ == "__main__":
    main(sys.argv[1])
