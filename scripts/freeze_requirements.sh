#!/usr/bin/env bash
# Re-pin requirements.txt from requirements.in in a throw-away venv. The ROS wheels also register
# the distributions they carry (rclpy, std_msgs, ...) which are not on PyPI by those names, so
# those lines are dropped from the freeze.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
python3.11 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q -r requirements.in
"$tmp/venv/bin/pip" freeze > "$tmp/freeze"
inner=$(grep '^ros-' "$tmp/freeze" | sed 's/==.*//; s/^ros-jazzy-//; s/^ros-//' | tr '-' '_' | tr 'A-Z' 'a-z')
{
  echo "# Pinned Python dependencies of the suite: make installs exactly these into .venv."
  echo "# Top-level names are in requirements.in; regenerate with scripts/freeze_requirements.sh."
  echo "setuptools==$("$tmp/venv/bin/python" -c 'import setuptools; print(setuptools.__version__)')"
  while read -r line; do
    name=$(echo "${line%%==*}" | tr '-' '_' | tr 'A-Z' 'a-z')
    case "$line" in ros-*) echo "$line"; continue ;; esac
    grep -qx "$name" <<<"$inner" || echo "$line"
  done < "$tmp/freeze"
} > requirements.txt
rm -rf "$tmp"
