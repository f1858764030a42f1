#!/usr/bin/env bash
# Install the package the way a user would and run it from a folder outside the source tree.
#   .ci/smoke.sh wheel WHEEL               the wheel `make wheel` built (must carry the native kernel)
#   .ci/smoke.sh sdist-without-rust SDIST  the sdist on a machine without Rust: PATH stripped of
#                                          cargo/rustc, CARGO_HOME/RUSTUP_HOME pointing nowhere; it
#                                          must install with the numpy engine and say so once
# PYTHON picks the interpreter for the clean venv (default python3; any CPython >= 3.11).
set -euo pipefail
mode=$1
artifact=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")
python=$(command -v "${PYTHON:-python3}")
work=$(mktemp -d "${TMPDIR:-/tmp}/sparsescan-smoke.XXXXXX")
trap 'rm -rf "$work"' EXIT
cd "$work"

case $mode in
  wheel)
    "$python" -m venv venv
    venv/bin/python -m pip install --quiet --upgrade pip
    venv/bin/python -m pip install --quiet "$artifact"
    # The library alone (no extras): it samples and reconstructs; the command says which extra it needs.
    (cd / && SPARSESCAN_DATA=/nonexistent "$work/venv/bin/python" -c "
import sparsescan
scene = sparsescan.load_scene()
depth, info = sparsescan.reconstruct(sparsescan.sample(scene, 'knn', ratio=0.2, rng=1), method='linear')
print('library without extras:', info.method, round(sparsescan.psnr(depth, scene.depth, mask=scene.valid), 2), 'dB')")
    if venv/bin/sparsescan --help > no-cli.txt 2>&1; then
      echo "smoke: the command ran without its 'cli' extra" >&2; exit 1
    fi
    grep -q "pip install 'sparsescan\[cli\]'" no-cli.txt || { cat no-cli.txt; exit 1; }
    venv/bin/python -m pip install --quiet "$artifact[cli]"
    expect_native=True ;;
  sdist-without-rust)
    # A PATH of links to every program on it but Rust's: rustup's cargo and rustc live in
    # ~/.cargo/bin, but Debian's (the embedded step installs them) live in /usr/bin beside
    # everything else, so no PATH entry can simply be dropped.
    no_rust_bin=$work/no-rust-bin
    mkdir -p "$no_rust_bin"
    IFS=: read -ra path_dirs <<< "$PATH"
    for dir in "${path_dirs[@]}"; do
      for program in "$dir"/*; do
        name=${program##*/}
        case $name in cargo*|rustc*|rustdoc*|rustup*|rust-*|clippy-driver) continue ;; esac
        if [ -f "$program" ] && [ -x "$program" ] && [ ! -e "$no_rust_bin/$name" ]; then
          ln -s "$program" "$no_rust_bin/$name"
        fi
      done
    done
    export PATH=$no_rust_bin CARGO_HOME=$work/no-cargo RUSTUP_HOME=$work/no-rustup
    unset CARGO RUSTC SPARSESCAN_NATIVE
    if command -v cargo >/dev/null || command -v rustc >/dev/null; then
      echo "smoke: cargo/rustc still on PATH ($(command -v cargo rustc)); cannot test the no-Rust install" >&2
      exit 1
    fi
    "$python" -m venv venv
    venv/bin/python -m pip install --quiet --upgrade pip
    # --no-cache-dir: a wheel cached from a build with Rust must not stand in for this build.
    venv/bin/python -m pip install --no-cache-dir -v "$artifact[cli]" > install.log 2>&1 || { tail -40 install.log; exit 1; }
    notices=$(grep -c 'sparsescan: native kernel not built' install.log || true)
    if [ "$notices" != 1 ]; then
      echo "smoke: expected the build to say once that the kernel is not built; it said so $notices times" >&2
      exit 1
    fi
    grep -m1 'sparsescan: native kernel not built' install.log
    expect_native=False ;;
  *) echo "usage: $0 wheel WHEEL | sdist-without-rust SDIST" >&2; exit 2 ;;
esac

export SPARSESCAN_DATA=${SPARSESCAN_DATA:-$work/no-data}
mkdir -p elsewhere && cd elsewhere
bin=$work/venv/bin
set -x
"$bin/sparsescan" --help > /dev/null
"$bin/sparsescan" --version
"$bin/python" -c "
import sparsescan
from sparsescan.engine import native_available
assert native_available() is $expect_native, ('native kernel built:', native_available())
assert '$work' in sparsescan.__file__, sparsescan.__file__
print('sparsescan', sparsescan.__version__, 'from', sparsescan.__file__, '; native kernel:', native_available())"
"$bin/sparsescan" run --sampler knn --ratio 0.2 --reconstructor l1-tv2 -o demo.png
test -s demo.png
"$bin/sparsescan" data list > data-list.txt
head -5 data-list.txt
set +x
echo "smoke ($mode): ok"
