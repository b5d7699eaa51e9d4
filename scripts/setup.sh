#!/usr/bin/env bash
# Set up lerobot-fold on a fresh Debian machine: headless GL + video libraries, the virtual
# environment at .venv/, and the project with its LeRobot plugins installed into it.
set -euo pipefail
cd "$(dirname "$0")/.."

GL_PACKAGES="libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 libosmesa6"
missing=$(for p in $GL_PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || echo "$p"; done)
if [ -n "$missing" ]; then
  if [ "$(id -u)" = 0 ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq $missing >/dev/null
  else
    echo "Missing Debian packages for headless rendering: $missing (run: sudo apt-get install $missing)" >&2
    exit 1
  fi
fi

PYTHON=${PYTHON:-}
if [ -z "$PYTHON" ]; then
  for candidate in python3.12 /root/.pyenv/versions/3.12.1/bin/python "$HOME/.pyenv/versions/3.12.1/bin/python"; do
    if command -v "$candidate" >/dev/null 2>&1 && "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))'; then
      PYTHON=$candidate; break
    fi
  done
fi
[ -n "$PYTHON" ] || { echo "Python 3.12 not found (LeRobot 0.6 needs it): set PYTHON=/path/to/python3.12" >&2; exit 1; }

[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# The project and its LeRobot plugin distributions (names must start with lerobot_*).
.venv/bin/python -m pip install -q -e ".[test]"
for plugin in policies/* envs/* robots/* teleoperators/*; do
  [ -f "$plugin/pyproject.toml" ] && .venv/bin/python -m pip install -q -e "$plugin"
done
echo "lerobot-fold is set up in .venv/"
