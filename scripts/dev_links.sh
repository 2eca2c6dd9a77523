#!/usr/bin/env bash
# Development without installing: link nodes/, shaders/, graphs/ and data/ under
# inkgraph/ (git-ignored) so that `PYTHONPATH=$PWD pytest tests` imports the
# working tree exactly as an installed inkgraph is laid out.
set -euo pipefail
cd "$(dirname "$0")/.."
for d in nodes shaders graphs data; do
  [ -e "inkgraph/$d" ] || ln -s "../$d" "inkgraph/$d"
done
echo "linked; run: PYTHONPATH=$PWD python -m pytest tests"
