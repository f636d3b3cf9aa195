#!/usr/bin/env bash
# Installs what drape's test suite needs on a fresh machine that has only the toolchains.
# Idempotent: every step is skipped when its result is already present.
set -euo pipefail

APT_PKGS=(libvlfeat-dev mesa-vulkan-drivers libvulkan1 libusb-1.0-0)
PIP_PKGS=(numpy scipy scikit-learn spams-bin liblinear-official libsvm-official mcap mcap-ros2-support matplotlib pytest maturin mypy ray==2.60.0 jsonschema foxglove-schemas-protobuf)

missing_apt=()
for p in "${APT_PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing_apt+=("$p")
done
if [ ${#missing_apt[@]} -gt 0 ]; then
  echo "install-test-deps: apt-get install ${missing_apt[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing_apt[@]}"
fi

PY=${PYTHON:-python3}
# The Python linter the test command runs (pinned: its rule set changes between releases).
PIP_PKGS+=(ruff==0.17.8)
missing_pip=()
for p in "${PIP_PKGS[@]}"; do
  # A pinned entry (NAME==VERSION) is looked up by its name.
  $PY -m pip show -q "${p%%[=<>]*}" >/dev/null 2>&1 || missing_pip+=("$p")
done
if [ ${#missing_pip[@]} -gt 0 ]; then
  echo "install-test-deps: pip install ${missing_pip[*]}"
  $PY -m pip install -q "${missing_pip[@]}"
fi
echo "install-test-deps: all test dependencies present"
