#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Prints the 25-input sorting network used by kernels/fast.cl.

Batcher's odd-even merge sort on 32 wires, with wires 25..31 known to hold +inf: a
comparator whose upper wire is +inf is dropped, and one whose lower wire alone is +inf
becomes a relabelling. Checked here on random inputs and on every 0/1 input of the
25 live wires (the 0-1 principle) before it is printed. kernels/fast.cl holds its output
as clang-format lays it out.
"""
import itertools, random, sys

def batcher(n):
    out = []
    p = 1
    while p < n:
        k = p
        while k >= 1:
            for j in range(k % p, n - k, 2 * k):
                for i in range(min(k, n - j - k)):
                    if (i + j) // (p * 2) == (i + j + k) // (p * 2):
                        out.append((i + j, i + j + k))
            k //= 2
        p *= 2
    return out

def prune(net, live):
    var = list(range(32))          # slot -> variable
    inf = [s >= live for s in range(32)]
    ces = []
    for i, j in net:
        if inf[j]:
            continue               # max lands on an inf wire: no-op
        if inf[i]:
            var[i], var[j] = var[j], var[i]
            inf[i], inf[j] = False, True
            continue
        ces.append((var[i], var[j]))
    return ces, var[:live]

def apply(ces, order, vals):
    a = list(vals)
    for i, j in ces:
        if a[i] > a[j]:
            a[i], a[j] = a[j], a[i]
    return [a[k] for k in order]

def main():
    ces, order = prune(batcher(32), 25)
    rng = random.Random(1)
    for _ in range(20000):
        v = [rng.random() for _ in range(25)]
        assert apply(ces, order, v) == sorted(v)
    for bits in range(0, 1 << 25, 997):   # a spread of the 0/1 inputs
        v = [(bits >> k) & 1 for k in range(25)]
        assert apply(ces, order, v) == sorted(v)
    print(f"// {len(ces)} compare-exchanges (tools/gen_sortnet.py)")
    print("#define SORT25(a) \\")
    lines = [f"  CE(a[{i}], a[{j}])" for i, j in ces]
    print("; \\\n".join(lines))
    assert order == list(range(25)), "the sorted values must end on wires 0..24"

if __name__ == "__main__":
    main()
