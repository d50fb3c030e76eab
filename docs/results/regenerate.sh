#!/usr/bin/env bash
# Rerun every benchmark into docs/results/, one folder per bench, one after another
# (never in parallel: they time frames on the same cores). Takes about 10-15 minutes
# on 2 cores; the docs quote these files, so commit what it writes.
#   docs/results/regenerate.sh            # from anywhere in the checkout
#   docs/results/regenerate.sh peers numerics     # only those steps, in this order
#   SHADELAB=shadelab PYTHON=python3 docs/results/regenerate.sh   # another install
set -euo pipefail
cd "$(dirname "$0")/../.."
S=${SHADELAB:-.venv/bin/shadelab}
R=docs/results

# The run numerics' tee'd file comes from (the benches record this themselves).
run_header() {
  echo "Written by \`docs/results/regenerate.sh\` from the command's stdout."
  echo
  echo "- command: \`$1\`"
  echo "- commit: $(git rev-parse --short HEAD)"
  echo "- date: $(date -u +%FT%TZ)"
  echo "- CPU:$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-) ($(nproc) cores)"
  echo "- load average (1/5/15 min) at start: $(cut -d' ' -f1-3 /proc/loadavg)"
  echo
}

run_footer() {
  echo
  echo "- load average (1/5/15 min) at end: $(cut -d' ' -f1-3 /proc/loadavg)"
}

timed() {  # NAME CMD...: run, then say how long it took on stderr
  local name=$1 start=$SECONDS
  shift
  "$@"
  echo "regenerate.sh: $name done in $((SECONDS - start)) s" >&2
}

PY=${PYTHON:-.venv/bin/python}

matrix() { timed matrix $S bench --out $R/matrix --force; }
normals() { timed normals $S bench normals --out $R/normals --force; }
peers() { timed peers $S bench peers --out $R/peers --force; }  # needs pip install -e '.[peers]'
overdraw() { timed overdraw $S bench overdraw --out $R/overdraw --force; }

variants() { timed variants $S bench variants --out $R/variants --force; }

viewer() {  # needs a display: a virtual one, at the size the viewer bench draws
  timed viewer xvfb-run -a -s "-screen 0 1920x1080x24" $S bench viewer --frames 120 \
    --out $R/viewer --force
}

auto() { timed auto $S bench auto --out $R/auto --force; }
auto_quick() { timed auto_quick $S bench auto --quick --out $R/auto-quick --force; }  # a smoke run, not quoted

numerics() {  # not a bench: the numerical limits docs/numerics.md quotes (a few seconds)
  mkdir -p $R/numerics
  { run_header "python tests/oracles/measure_numerics.py"; timed numerics "$PY" tests/oracles/measure_numerics.py
    run_footer; } | tee $R/numerics/summary.md
}

steps=("$@")
[ $# -gt 0 ] || steps=(matrix normals peers overdraw variants viewer auto numerics)
for name in "${steps[@]}"; do "$name"; done
