# Every target creates the virtual environment when it is missing, so each works on a fresh clone.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# auto: build the Rust kernel when cargo is found, else install with the numpy engine (setup.py);
# CI sets required so that a broken kernel build fails instead of passing on the slower engine.
export SPARSESCAN_NATIVE ?= auto
export CARGO_BUILD_JOBS ?= 2

.PHONY: test-ouster demo test bench clean native-test wheel smoke sdist-without-rust docs typecheck clippy lint embedded

# The Rust sources are inputs too: an editable install does not rebuild the extension itself.
NATIVE_SOURCES := $(shell find native -name '*.rs' -not -path '*/target/*' -not -path 'native/fuzz/*' 2>/dev/null) $(wildcard native/*/Cargo.toml)

# One environment for everything (the extras test, dask, docs, dev: pyproject.toml).
# A _native.cpython-*.so left by an earlier (maturin) build would shadow the abi3 one built here.
$(STAMP): pyproject.toml setup.py $(NATIVE_SOURCES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	rm -f src/sparsescan/_native.cpython-*.so
	$(BIN)/python -m pip install --quiet -e '.[all,test,docs,dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/sparsescan run $(SCENE) --sampler knn --ratio 0.2 --reconstructor l1-tv2 -o demo.png

# One BLAS/OpenMP thread: the suite runs on 2 cores and oversubscription made single scipy calls
# take seconds instead of milliseconds.
test: $(STAMP) native-test
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 SPARSESCAN_DATA=$${SPARSESCAN_DATA:-../shared/data} $(BIN)/python -m pytest -q
	$(MAKE) test-ouster

# The Ouster reader against the vendor's ouster-sdk, in an environment of its own: the SDK pins
# click < 8.1.8, which the command line's tests (click >= 8.2's CliRunner) cannot share. The
# package runs from src/ with the kernel the main environment built (an abi3 module).
OUSTER_VENV := .venv-ouster
OUSTER_STAMP := $(OUSTER_VENV)/.installed
$(OUSTER_STAMP): pyproject.toml
	test -x $(OUSTER_VENV)/bin/python || $(PYTHON) -m venv $(OUSTER_VENV)
	$(OUSTER_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(OUSTER_VENV)/bin/python -m pip install --quiet "ouster-sdk>=0.13" numpy scipy PyWavelets imageio pillow \
	  lazy_loader pytest hypothesis pytest-timeout
	touch $(OUSTER_STAMP)

test-ouster: $(STAMP) $(OUSTER_STAMP)
	OMP_NUM_THREADS=1 SPARSESCAN_DATA=$${SPARSESCAN_DATA:-../shared/data} PYTHONPATH=src \
	  $(OUSTER_VENV)/bin/python -m pytest -q -p no:cacheprovider tests/test_sequence_sources.py -k ouster \
	  -p no:asyncio

# The Rust kernel and its C ABI: cargo tests (with the shared vectors and the header check), clippy
# on the whole workspace (the fuzz crate is outside it), then a C program linked against the static
# library, under ASan and UBSan.
CARGO ?= $(shell command -v cargo 2>/dev/null || echo $$HOME/.cargo/bin/cargo)
CC ?= cc
native-test:
	cd native && CARGO_BUILD_JOBS=$${CARGO_BUILD_JOBS:-2} $(CARGO) test -p sparsescan-kernel -p sparsescan-ffi
	cd native && CARGO_BUILD_JOBS=$${CARGO_BUILD_JOBS:-2} $(CARGO) clippy --workspace --all-targets -- -D warnings
	cd native && CARGO_BUILD_JOBS=$${CARGO_BUILD_JOBS:-2} $(CARGO) build -p sparsescan-ffi
	$(CC) -std=c11 -Wall -Wextra -Werror -g -fsanitize=address,undefined -fno-sanitize-recover=all \
	  -fno-omit-frame-pointer -Inative/include native/ctest/test_sparsescan.c \
	  native/target/debug/libsparsescan.a -lpthread -ldl -lm -o native/target/test_sparsescan
	native/target/test_sparsescan

# The kernel on the embedded targets (docs/kernel.md, "On a controller"): Debian's toolchain and
# QEMU, installed when missing; the kernel for riscv32imc and thumbv7em; the bare-metal harness,
# its panic-path check, and its run under QEMU, which fails on any pattern bit that differs from
# the host kernel's.
embedded: $(STAMP)
	PYTHON=$(BIN)/python SPARSESCAN_DATA=$${SPARSESCAN_DATA:-../shared/data} .ci/embedded.sh

# The sdist, then from it one abi3 wheel (every CPython >= 3.11) with the kernel, repaired to a
# manylinux tag by auditwheel (patchelf comes as a wheel), then checked: dist/*.tar.gz, dist/*.whl.
wheel: $(STAMP)
	rm -rf dist
	SPARSESCAN_NATIVE=required $(BIN)/python -m build --outdir dist/build .
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/auditwheel repair --wheel-dir dist dist/build/*.whl
	mv dist/build/*.tar.gz dist/
	rm -rf dist/build
	$(BIN)/auditwheel show dist/*.whl
	$(BIN)/python .ci/check_wheel.py --native dist/*.whl

# The wheel in a clean virtual environment outside the source tree: --help, --version, the main
# job on the synthetic scene, data list.
smoke: wheel
	.ci/smoke.sh wheel dist/*.whl

# The sdist on a machine without Rust: PATH without cargo/rustc, CARGO_HOME/RUSTUP_HOME nowhere.
sdist-without-rust: wheel
	.ci/smoke.sh sdist-without-rust dist/*.tar.gz

# The docs site (MkDocs + mkdocstrings), warnings as errors: site/.
docs: $(STAMP)
	$(BIN)/mkdocs build --strict --site-dir site

typecheck: $(STAMP)
	$(BIN)/mypy

clippy:
	cd native && $(CARGO) clippy --workspace --all-targets -- -D warnings

lint: typecheck clippy

bench: $(STAMP)
	SPARSESCAN_DATA=$${SPARSESCAN_DATA:-../shared/data} $(BIN)/python benchmarks/run.py $(BENCH_ARGS)

clean:
	rm -rf $(VENV) $(OUSTER_VENV) build dist site *.egg-info src/*.egg-info src/sparsescan/_native*.so
