# wbcgen — two entry points for a fresh clone:
#   make demo   set up, generate, build, simulate, plot
#   make test   set up, then run the whole test suite
#   make rough  (extra) the four ch. 4 rough-terrain scenarios with plots and videos in out/
# Both do every set-up step themselves (apt packages when run as root, a venv, pip install).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
APT_PACKAGES := gcc-arm-none-eabi gcc-aarch64-linux-gnu clang libclang-rt-14-dev libeigen3-dev valgrind \
                libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 ffmpeg

.PHONY: setup apt venv test demo rough clean

setup: apt venv

# Debian packages: cross-compilers, clang (sanitizers, libFuzzer), Eigen (Pinocchio C++ bench), valgrind,
# offscreen GL for the MuJoCo videos (Mesa EGL, OSMesa fallback) and ffmpeg (H.264 encoding).
apt:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then echo "[setup] apt-get install$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	  else echo "[setup] missing Debian packages:$$missing (run as root or: sudo apt-get install$$missing)"; fi; \
	fi

venv: $(BIN)/.installed

$(BIN)/.installed: pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	@touch $@

test: setup
	$(MAKE) -C runtime_c
	$(BIN)/python -m pytest -q

demo: setup
	$(BIN)/wbcgen demo

# The four rough-terrain scenarios of thesis ch. 4.5, full length, each with plots and video in out/
ROUGH := towr_artificial towr_slopes3d towr_altitude towr_asymmetric
rough: setup
	@for s in $(ROUGH); do $(BIN)/wbcgen sim $$s --out out/$$s --video || exit 1; done

clean:
	rm -rf runtime_c/build build .pytest_cache
