"""Which of the kernel's entry points in a linked harness can reach a panic, and whether it allocates.

Reads the disassembly of the harness (``llvm-objdump -d -C --line-numbers``, raw bytes shown so
that lld's fill between functions is skipped), builds the direct
call graph (Arm ``bl``/``b.w``/branches to another function; RISC-V ``jal``/``j`` and
``auipc``+``jalr`` pairs), and walks it from each ``api_*`` function of ``src/main.rs`` (one per
kernel entry point the harness calls). A path to ``core::panicking::*`` (or core's other panic
helpers) is printed with the source line of the call that leaves kernel code; an indirect call
in a reachable function is reported too, since its target is unknown. Allocation: the linked
program has no allocator, so ``__rust_alloc`` (or any ``alloc::`` symbol) must be absent.
Also printed: the bytes of code reachable from the entry points (the kernel's code, without the
harness's).

    python native/embedded/panic_paths.py --objdump llvm-objdump ELF

There is no list of allowed paths: since the exact tau solver's quickselect replaced core's sort
(docs/kernel.md §9), no entry point reaches a panic on riscv32imc or thumbv7em, and any path a
change brings back fails the check.

Exit status: 0 when nothing allocates and no entry point reaches a panic or an indirect call,
1 otherwise, 2 when the disassembly cannot be read.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from collections import deque
from dataclasses import dataclass, field

FUNCTION = re.compile(r"^([0-9a-f]+) <(.+)>:$")
INSTRUCTION = re.compile(r"^\s+([0-9a-f]+):\s+((?:[0-9a-f]{2} )+)\s*(\S+)\s*(.*)$")
#: lld fills the gaps between Arm functions with 0xd4 bytes, which decode as branches (bmi).
ARM_FILL = re.compile(r"^(?:d4 )+$")
SOURCE_LINE = re.compile(r"^; (/.+:\d+)")
DIRECT_TARGET = re.compile(r"\b(?:0x)?([0-9a-f]+) <[^>]+>")
ARM_CALLS = {"bl", "b", "b.w", "blx", "cbz", "cbnz"}
ARM_INDIRECT = {"blx", "bx"}
RISCV_CALLS = {"jal", "j"}
PANIC = re.compile(r"^core::panicking::|panic_on_ord_violation|^core::slice::index::|^core::option::unwrap_failed|"
                   r"^core::result::unwrap_failed|panic_const|^rust_begin_unwind$|^sparsescan_embedded::panic$")
ALLOCATION = re.compile(r"__rust_alloc|__rg_alloc|^alloc::")


@dataclass
class Function:
    name: str
    start: int
    size: int = 0
    calls: dict[str, str] = field(default_factory=dict)  # callee -> source line of the first call
    indirect: list[str] = field(default_factory=list)


def disassemble(objdump: str, elf: str) -> str:
    return subprocess.run([objdump, "-d", "-C", "--line-numbers", elf],
                          check=True, capture_output=True, text=True).stdout


def call_graph(text: str) -> dict[str, Function]:
    functions: dict[str, Function] = {}
    starts: list[tuple[int, str]] = []
    current: Function | None = None
    line = ""
    pending_auipc: dict[str, int] = {}
    unresolved: list[tuple[Function, int, str]] = []
    for row in text.splitlines():
        if match := FUNCTION.match(row):
            name = match.group(2)
            # Labels inside a function: Arm mapping symbols ($t code, $d data), RISC-V's .L labels.
            if name.startswith(("$", ".L")):
                continue
            current = functions.setdefault(name, Function(name, int(match.group(1), 16)))
            starts.append((current.start, name))
            pending_auipc.clear()
            continue
        if match := SOURCE_LINE.match(row):
            line = match.group(1)
            continue
        match = INSTRUCTION.match(row)
        if current is None or match is None:
            continue
        if ARM_FILL.match(match.group(2)):
            continue
        address, mnemonic, operands = int(match.group(1), 16), match.group(3), match.group(4)
        if mnemonic == "auipc":
            register, _, immediate = operands.partition(",")
            pending_auipc[register.strip()] = address + (int(immediate.strip(), 0) << 12)
            continue
        if mnemonic in ("jalr", "jr") and "(" in operands:
            offset, register = re.search(r"(-?\d+)\((\w+)\)", operands).groups()
            base = pending_auipc.get(register)
            if base is None:
                current.indirect.append(f"{mnemonic} {operands} at {line or hex(address)}")
            else:
                unresolved.append((current, (base + int(offset)) & 0xFFFFFFFF, line))
            continue
        if mnemonic in ARM_INDIRECT and "<" not in operands and not operands.startswith("lr"):
            current.indirect.append(f"{mnemonic} {operands} at {line or hex(address)}")
            continue
        base_mnemonic = mnemonic.split(".")[0] if mnemonic.startswith("b") else mnemonic
        is_branch = mnemonic in ARM_CALLS or mnemonic in RISCV_CALLS or base_mnemonic.startswith("b")
        if is_branch and (target := DIRECT_TARGET.search(operands)):
            # By address: the annotation may name a label inside the target function.
            unresolved.append((current, int(target.group(1), 16), line))
    starts.sort()
    addresses = [start for start, _ in starts]
    for (start, name), (following, _) in zip(starts, starts[1:] + [(_end_of_code(text), "")]):
        functions[name].size = following - start
    for function, target, line in unresolved:
        index = _bisect(addresses, target)
        if index >= 0 and starts[index][1] != function.name:
            function.calls.setdefault(starts[index][1], line)
    return functions


def _end_of_code(text: str) -> int:
    last = 0
    for row in text.splitlines():
        if match := INSTRUCTION.match(row):
            last = int(match.group(1), 16)
    return last + 4


def reachable(functions: dict[str, Function], entries: list[str]) -> set[str]:
    seen, queue = set(entries), deque(entries)
    while queue:
        function = functions.get(queue.popleft())
        for callee in function.calls if function else ():
            if callee not in seen:
                seen.add(callee)
                queue.append(callee)
    return seen


def _bisect(addresses: list[int], target: int) -> int:
    low, high = 0, len(addresses)
    while low < high:
        middle = (low + high) // 2
        if addresses[middle] <= target:
            low = middle + 1
        else:
            high = middle
    return low - 1


def panic_paths(functions: dict[str, Function], entry: str) -> tuple[list[list[str]], list[str]]:
    """The shortest path from ``entry`` to each panic function it reaches, and its indirect calls."""
    parent: dict[str, str | None] = {entry: None}
    queue = deque([entry])
    paths, indirect = [], []
    while queue:
        name = queue.popleft()
        function = functions.get(name)
        if function is None:
            continue
        indirect += [f"{name}: {call}" for call in function.indirect]
        for callee, line in function.calls.items():
            if callee in parent:
                continue
            parent[callee] = name
            if PANIC.search(callee):
                path = [f"{callee} (called at {line or '?'})"]
                step = name
                while step is not None:
                    path.append(step)
                    step = parent[step]
                paths.append(path[::-1])
            else:
                queue.append(callee)
    return paths, indirect


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("elf", help="the linked harness")
    parser.add_argument("--objdump", default="llvm-objdump", help="an llvm-objdump that knows the target")
    args = parser.parse_args(argv)
    try:
        functions = call_graph(disassemble(args.objdump, args.elf))
    except (OSError, subprocess.CalledProcessError) as error:
        print(f"cannot disassemble {args.elf} with {args.objdump}: {error}", file=sys.stderr)
        return 2
    entries = sorted(name for name in functions if re.search(r"::api_\w+$", name))
    if not entries:
        print(f"{args.elf}: no api_* entry points found", file=sys.stderr)
        return 2
    allocating = sorted(name for name in functions if ALLOCATION.search(name))
    # The entry points hold the kernel code inlined into them.
    kernel = reachable(functions, entries)
    code = sum(functions[name].size for name in kernel if name in functions)
    print(f"{args.elf}: {len(functions)} functions; allocation symbols: {', '.join(allocating) or 'none'}; "
          f"{code} bytes of code in the entry points and the {len(kernel) - len(entries)} functions they reach")
    failed = bool(allocating)
    for entry in entries:
        paths, indirect = panic_paths(functions, entry)
        short = entry.rsplit("::", 1)[-1]
        print(f"  {short}: {'no panic reachable' if not paths else f'{len(paths)} panic path(s)'}")
        for path in paths:
            print("    PANIC: " + " -> ".join(step.rsplit("::", 1)[-1] for step in path))
        for call in indirect:
            print(f"    indirect call (target unknown): {call}")
        failed |= bool(paths) or bool(indirect)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
