"""The cyclic garbage collector's setting while a replay runs (the replay's process and its helper).

A replay allocates short-lived objects by the million (events, samples, figures, output records)
and almost no reference cycles. At Python's default first threshold (700 allocations) a young
collection runs every few messages and promotes the objects still in use, and the older
collections this triggers walk the whole heap: about 8 % of the replay's process on the
benchmark bag (measured with ``gc.callbacks``, 20 Dec: 0.30-0.38 s of collections per replay),
near nothing at ``YOUNG_THRESHOLD``. Memory is not at stake: what the replay allocates is freed
by reference counting; the collector still runs, less often.
"""
from __future__ import annotations

import gc
from contextlib import contextmanager

YOUNG_THRESHOLD = 20_000


def raise_young_threshold(young: int = YOUNG_THRESHOLD) -> tuple:
    """Raise the first threshold to at least `young`; returns the thresholds before."""
    old = gc.get_threshold()
    gc.set_threshold(max(young, old[0]), *old[1:])
    return old


@contextmanager
def fewer_collections(young: int = YOUNG_THRESHOLD):
    """``raise_young_threshold`` for the duration; the thresholds are restored after."""
    old = raise_young_threshold(young)
    try:
        yield
    finally:
        gc.set_threshold(*old)
