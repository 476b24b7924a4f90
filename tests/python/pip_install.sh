#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `pip install .` (scikit-build-core and pybind11 from PyPI) builds a wheel of the module that
# imports and denoises from a virtual environment outside the source tree.
# Usage: pip_install.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
venv="$build/pip-venv"
[ -x "$venv/bin/python" ] || /usr/bin/python3 -m venv --system-site-packages "$venv"
"$venv/bin/pip" install -q --disable-pip-version-check "$src"
cd "$(mktemp -d)"
"$venv/bin/python" - <<'PY'
import numpy as np
import fhdenoise
assert "site-packages" in fhdenoise.__file__, fhdenoise.__file__
b = np.random.default_rng(0).exponential(1.0, (32, 48, 3)).astype(np.float32)
out = fhdenoise.Denoiser(device="cpu").denoise(b)
assert out.shape == (32, 48, 3) and out.std() < 0.5 * b.std()
print("ok: pip-installed fhdenoise", fhdenoise.__version__, "from", fhdenoise.__file__)
PY
