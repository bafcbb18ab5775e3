#!/usr/bin/env bash
# Idempotent dependency installer for Debian 12: installs only the packages that are missing.
# Usage: tools/install-deps.sh [--with GROUP ...]   groups: base (always), net, compose
# (net: tshark for the RTPS capture recipe of docs/monitoring.md, iptables)
set -euo pipefail

base=(build-essential cmake g++ pkg-config git clang-14 libclang-rt-14-dev
      libgtest-dev libgmock-dev libbenchmark-dev
      libeigen3-dev libspdlog-dev libfmt-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev libsqlite3-dev
      libzstd-dev zlib1g-dev python3-zstandard libboost-dev
      libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
      libdart-dev   # the DART world (plant.engine: dart, docs/worlds.md)
      cyclonedds-dev cyclonedds-tools
      python3 python3-yaml python3-numpy python3-matplotlib
      openssl libssl-dev   # openssl: tandem keystore; libssl-dev: fastrtps-config.cmake asks for OpenSSL
      iproute2 iptables procps
      tmux)   # `tandem push` is tested in a terminal tmux drives
net=(tshark iptables)
compose=(podman podman-compose runc catatonit debootstrap)

wanted=("${base[@]}")
while [ $# -gt 0 ]; do
  case "$1" in
    --with) shift; group="${1:-}"
            case "$group" in
              net) wanted+=("${net[@]}") ;;
              compose) wanted+=("${compose[@]}") ;;
              *) echo "install-deps: unknown group '$group' (expected net or compose)" >&2; exit 2 ;;
            esac ;;
    -h|--help) sed -n '2,3p' "$0" | sed 's/^# //'; exit 0 ;;
    *) echo "install-deps: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

missing=()
for pkg in "${wanted[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done
# node and npm, for the tests' independent clients from npm (tests/js): Debian's packages, unless
# a node with npm is already installed (another distribution's nodejs package ships npm itself).
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  missing+=(nodejs npm)
  wanted+=(nodejs npm)
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#wanted[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo_cmd=""
[ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
export DEBIAN_FRONTEND=noninteractive
if printf '%s\n' "${missing[@]}" | grep -qx tshark; then
  # wireshark-common asks whether non-root users may capture: no (captures here run as root).
  echo "wireshark-common wireshark-common/install-setuid boolean false" | $sudo_cmd debconf-set-selections
fi
$sudo_cmd apt-get update -qq
$sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
