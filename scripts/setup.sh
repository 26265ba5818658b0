#!/usr/bin/env bash
# Sets up a fresh machine for lerobot-flap: the Debian packages headless MuJoCo and torchcodec need,
# a Python 3.12 virtual environment in .venv, and the package with its pinned dependencies.
# Idempotent: each part is skipped when it is already in place.
set -euo pipefail
cd "$(dirname "$0")/.."

DEB_PACKAGES=(libegl1 libgl1 libosmesa6 libavcodec59 libavformat59 libavutil57 libswscale6 libswresample4
  libavdevice59 libavfilter8)
missing=()
for pkg in "${DEB_PACKAGES[@]}"; do
  dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
if ((${#missing[@]})); then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    echo "setup: installing Debian packages: ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    echo "setup: installed ${missing[*]}"
  else
    echo "setup: missing Debian packages (install them as root): ${missing[*]}" >&2
  fi
else
  echo "setup: Debian packages already present"
fi

find_python() {
  for cand in python3.12 "$HOME"/.pyenv/versions/3.12*/bin/python3.12 /usr/bin/python3.12 /usr/local/bin/python3.12; do
    if "$cand" -c 'import sys; assert sys.version_info[:2] == (3, 12)' >/dev/null 2>&1; then
      echo "$cand"; return 0
    fi
  done
  return 1
}

if [ ! -x .venv/bin/python ]; then
  PY=$(find_python) || { echo "setup: Python 3.12 not found (LeRobot 0.6 needs it)" >&2; exit 1; }
  echo "setup: creating .venv with $PY"
  "$PY" -m venv .venv
fi

stamp=.venv/.flap-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "setup: installing lerobot_policy_flap and its dependencies into .venv (a few minutes on a fresh machine)"
  # (this machine's pip config names a local index folder that may not exist: drop those warnings)
  .venv/bin/pip install -q --upgrade pip 2>&1 | { grep -v "is ignored: it is neither" || true; }
  .venv/bin/pip install -q -e ".[test]" 2>&1 | { grep -v "is ignored: it is neither" || true; }
  touch "$stamp"
  echo "setup: done"
else
  echo "setup: .venv is up to date"
fi
