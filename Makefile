# Anima: `make demo` and `make test` set everything up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml requirements.lock | cksum | cut -d' ' -f1)
export JAX_PLATFORMS ?= cpu

# Debian packages for offscreen rendering (EGL, with OSMesa as the fallback)
RENDER_DEBS := libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgbm1 libosmesa6

# The studio page (anima/studio/web, TypeScript + Vite) builds into anima/studio/static;
# the exported page (`anima export RUN --web OUT`, docs/web-export.md) into
# anima/studio/static_export.
WEB        := anima/studio/web
WEB_OUT    := anima/studio/static/index.html
WEB_EXPORT_OUT := anima/studio/static_export/index.html
NODE_STAMP := $(WEB)/node_modules/.installed-$(shell cat $(WEB)/package.json $(WEB)/package-lock.json | cksum | cut -d' ' -f1)
WEB_SRC    := $(shell find $(WEB)/src $(WEB)/index.html $(WEB)/vite.config.ts $(WEB)/tsconfig.json -type f 2>/dev/null)
WEB_EXPORT_SRC := $(shell find $(WEB)/src $(WEB)/export $(WEB)/vite.export.config.ts $(WEB)/tsconfig.json -type f 2>/dev/null)

.PHONY: install debs chromium web demo test test-fast bench lock clean

install: debs chromium $(STAMP) web

debs:
	@command -v dpkg-query >/dev/null || { echo "no dpkg: install $(RENDER_DEBS) yourself"; exit 0; }; \
	missing=$$(for p in $(RENDER_DEBS); do dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:" $$missing; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	fi

# Debian's Chromium, for the studio's end-to-end tests (Playwright drives it; no browser download)
chromium:
	@command -v dpkg-query >/dev/null || { echo "no dpkg: install chromium yourself for tests/e2e"; exit 0; }; \
	if ! dpkg-query -W -f='$${Status}' chromium 2>/dev/null | grep -q "ok installed"; then \
	  echo "installing Debian packages: chromium"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium; \
	fi

web: $(WEB_OUT) $(WEB_EXPORT_OUT)

$(NODE_STAMP): $(WEB)/package.json $(WEB)/package-lock.json
	@command -v npm >/dev/null || { echo "npm is missing: install Node.js 20+ to build the studio page"; exit 1; }
	npm --prefix $(WEB) ci --no-audit --no-fund
	touch $@

$(WEB_OUT): $(NODE_STAMP) $(WEB_SRC)
	npm --prefix $(WEB) run build
	touch $@

$(WEB_EXPORT_OUT): $(NODE_STAMP) $(WEB_EXPORT_SRC)
	npm --prefix $(WEB) run build:export
	touch $@

$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c requirements.lock -e '.[dev]'
	rm -f $(VENV)/.installed-*
	touch $@

# The main job on the bundled default: check it, then open the studio on a workspace
# with every shipped trained preset (presets/NAME/, copied into its runs/) ready to
# steer in the Play tab; the URL is printed. With no shipped policy, a short run of
# the default is trained first (about a minute on 2 cores) so there is one to play.
DEMO_WS ?= studio-workspace
demo: install
	$(BIN)/anima check presets/velocity-run.yaml
	@if ls presets/*/checkpoints/*.ckpt >/dev/null 2>&1; then \
	  echo "shipped policies:" $$(dirname $$(dirname $$(ls presets/*/checkpoints/*.ckpt)) | xargs -n1 basename | sort -u); \
	elif [ ! -d $(DEMO_WS)/runs/velocity-run-demo ]; then \
	  $(BIN)/anima train presets/velocity-run.yaml --run-dir $(DEMO_WS)/runs/velocity-run-demo --steps 300000; \
	fi
	$(BIN)/anima studio --workspace $(DEMO_WS)

# Two passes: the tests that time nothing, TEST_WORKERS at a time (pytest-xdist; a
# file's tests stay together, so its fixtures are built once), then the ``alone`` ones
# (the studio's and the browser's, which time frame streams and answers) one at a time.
TEST_WORKERS ?= 2
PARALLEL := -n $(TEST_WORKERS) --dist loadfile

test: install
	$(BIN)/python -m pytest $(PARALLEL) -m "not alone"
	$(BIN)/python -m pytest -m alone
	npm --prefix $(WEB) test

# The tests not marked slow (no training, MJX compilation, browser or subprocess): about
# ten minutes on 2 cores; `make test` runs them all.
test-fast: install
	$(BIN)/python -m pytest $(PARALLEL) -m "not slow and not alone"
	$(BIN)/python -m pytest -m "not slow and alone"
	npm --prefix $(WEB) test

bench: install
	$(BIN)/anima bench

# Re-pin every transitive dependency after changing pyproject.toml.
lock:
	$(BIN)/python -m pip freeze --exclude-editable | grep -v '^-e' > requirements.lock

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
