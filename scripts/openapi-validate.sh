#!/usr/bin/env bash
# Validates the committed OpenAPI document, openapi/openapi.json, against the OpenAPI 3.1
# specification with openapi-spec-validator (installed, pinned, into its own venv). The document
# the service serves at /openapi.json is the committed one: tests/openapi.rs keeps them equal.
#   bash scripts/openapi-validate.sh [FILE]   # default openapi/openapi.json
set -euo pipefail
cd "$(dirname "$0")/.."
DOCUMENT=${1:-openapi/openapi.json}
VENV=${VENV:-.venv-openapi}
VALIDATOR_VERSION=0.9.0
if [ ! -x "$VENV/bin/openapi-spec-validator" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet "openapi-spec-validator==$VALIDATOR_VERSION"
fi
"$VENV/bin/openapi-spec-validator" --schema 3.1 --validation-errors all "$DOCUMENT"
