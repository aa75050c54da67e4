#!/usr/bin/env bash
# Installs Debian's single-node Slurm (slurm-wlm: controller, node daemon and client commands) and
# munge, its authentication service, unless they are already there. Needs root and Debian's apt.
set -euo pipefail

if command -v slurmctld slurmd sbatch munged mungekey >/dev/null 2>&1 \
    && [ "$(command -v slurmctld slurmd sbatch munged mungekey | wc -l)" = 5 ]; then
    exit 0
fi
export DEBIAN_FRONTEND=noninteractive
# .ci/run updates the package lists once for every service it installs (APT_UPDATED=1).
[ -n "${APT_UPDATED:-}" ] || apt-get update -qq
# The packages' service scripts are not started (no systemd, and policy-rc.d may deny them):
# scripts/slurm/up.sh starts the daemons itself.
apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
