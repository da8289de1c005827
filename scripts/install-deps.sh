#!/usr/bin/env bash
# Installs the Debian 12 packages fmeanet builds against. Idempotent: packages already installed are
# skipped, so a second run costs a few dpkg queries. Set FMEA_SKIP_DEPS=1 to skip entirely.
# Optional extras, never installed by `make test` or `make demo`:
#   --bench (or FMEA_BENCH_DEPS=1)  also python3-torch, for bench/compare_pytorch.py
#   --fuzz  (or FMEA_FUZZ_DEPS=1)   also clang-15 and libfuzzer-15-dev, for `make fuzz`
#   --python-examples (or FMEA_PYTHON_EXAMPLE_DEPS=1)  also python3-torch and python3-matplotlib,
#                                   for examples/python (the PPO loop and the plots)
set -euo pipefail

bench=0
fuzz=0
python_examples=0
[[ "${FMEA_BENCH_DEPS:-0}" == "1" ]] && bench=1
[[ "${FMEA_PYTHON_EXAMPLE_DEPS:-0}" == "1" ]] && python_examples=1
[[ "${FMEA_FUZZ_DEPS:-0}" == "1" ]] && fuzz=1
for arg in "$@"; do
  case "$arg" in
    --bench) bench=1 ;;
    --fuzz) fuzz=1 ;;
    --python-examples) python_examples=1 ;;
    *) echo "install-deps: unknown option '$arg' (known: --bench, --fuzz, --python-examples)" >&2
       exit 2 ;;
  esac
done

if [[ "${FMEA_SKIP_DEPS:-0}" == "1" ]]; then
  echo "install-deps: FMEA_SKIP_DEPS=1, skipping"
  exit 0
fi

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libboost-graph-dev nlohmann-json3-dev libcli11-dev
  libceres-dev libnlopt-cxx-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcairo2-dev libgif-dev zlib1g-dev
  libcsv-dev graphviz chromium
  libtorch-dev libopenblas0-openmp libgloo-dev
  # The Python module (python/) and its tests: built and run by `make test` when present;
  # python3-pil writes the GIF of examples/python/watch_policy.py (rgb_array frames).
  pybind11-dev python3-dev python3-numpy python3-pytest python3-pil
)
if [[ $bench -eq 1 ]]; then packages+=(python3-torch); fi
if [[ $fuzz -eq 1 ]]; then packages+=(clang-15 libfuzzer-15-dev); fi
if [[ $python_examples -eq 1 ]]; then packages+=(python3-torch python3-matplotlib); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "install-deps: installing ${#missing[@]} package(s): ${missing[*]}"
sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null; then sudo_cmd=(sudo); else
    echo "install-deps: need root (or sudo) to install: ${missing[*]}" >&2; exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
if ! "${sudo_cmd[@]}" apt-get update -qq; then
  echo "install-deps: 'apt-get update' failed; check the network or /etc/apt/sources.list" >&2
  exit 1
fi
if ! "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"; then
  failed=()
  for p in "${missing[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || failed+=("$p")
  done
  echo "install-deps: these packages failed to install: ${failed[*]}" >&2
  exit 1
fi
echo "install-deps: done"
