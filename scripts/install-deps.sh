#!/usr/bin/env bash
# Installs every build, test and runtime dependency of astroconv from Debian 12 packages.
# Idempotent: packages already installed are skipped by apt-get. Used by the README, .ci/run
# and docker/Dockerfile, so all three build with the same toolchain.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git ca-certificates
  # core: errors and strings, linear algebra, datasets, logging, PNG (zlib)
  libabsl-dev libeigen3-dev libhdf5-dev hdf5-tools libspdlog-dev libfmt-dev zlib1g-dev
  # learning
  libsvm-dev libsvm-tools gnuplot-nox
  # planning: the baseline planner's integer-programming solver (COIN-OR CBC, EPL-2.0)
  coinor-libcbc-dev
  # serving
  libgrpc++-dev libgrpc-dev protobuf-compiler protobuf-compiler-grpc libprotobuf-dev prometheus-cpp-dev
  python3 python3-grpcio python3-protobuf python3-h5py python3-numpy
  # the Python client package: its build (pip, setuptools, wheel, venv), its plot and its tests
  python3-pip python3-setuptools python3-wheel python3-venv python3-matplotlib python3-pytest
  # tests and benchmarks: TLS certificates (openssl), /metrics (curl), fuzzers (clang, libFuzzer
  # and the sanitizers' runtimes), the thread-safety analysis (clang) and clang-format
  libgtest-dev libgmock-dev libbenchmark-dev openssl curl clang libclang-rt-14-dev clang-format
  # operations tests: the container image without a Docker engine, a single-node Slurm cluster,
  # the Kubernetes manifests
  buildah debootstrap slurm-wlm munge python3-yaml
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
