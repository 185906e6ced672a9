#!/usr/bin/env bash
# Reproduce the contact model shipped in src/carote/contact/models/default.npz (issue 12 section 5).
#
#   scripts/train_default_model.sh [DATA...]
#
# DATA: dataset folders or collections (default: $CAROTE_CONTACT_DATA, else /tmp/devdata, the
# development collection: flat, step, stairs, rubble, mixed, 3 episodes x 15 s each, made with
# `carote contact dataset --course C --episodes 3 --seed 7 --duration 15 --out /tmp/devdata/C`).
# The same data and seed give a byte-identical file; training takes about 10 s on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$#" -eq 0 ]; then
    set -- "${CAROTE_CONTACT_DATA:-/tmp/devdata}"
fi
PYTHON="${PYTHON:-python}"
PYTHONPATH=src "$PYTHON" -m carote.cli contact train --data "$@" \
    --out src/carote/contact/models/default.npz --seed 0
