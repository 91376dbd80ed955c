"""How a kernel samples signals for a live run's master: the layout of DQ, and of the ring DR.

A live run's master (the XCP server's DAQ lists, the web console's scopes) binds lists of
signals to events: the frame, each `every` task, each `on` event (codegen/module.py's
`SampleEvent`). The kernel copies a list's signals into the ring DR at the frame its event
fires (every `prescaler`-th time), so a row holds the values of one frame, never a mix of two:
that is the only consistency a reader of a kernel that runs on needs (docs/xcp.md). The kernel
reads what to sample from DQ (int64), which the host writes while the kernel runs, from another
thread, on the hardware backend in the middle of its single call. This module is plain Python:
the code generator and the host (backends/samples.py) read these numbers.

DQ:
- CONTROL: 0, nothing sampled (a run without a master pays one load and a test per frame);
  else `generation * 256 + lists`: the kernel samples `lists` lists of the bank of that
  generation (generation % 2). The host writes the other bank, then CONTROL: a change is one
  store, and the kernel reads CONTROL once per frame.
- ROWS, the ring's rows; WRITTEN, the rows the kernel has written (row WRITTEN % ROWS next);
  SEEN, the CONTROL the kernel read at its last frame (written every frame); IN_CALL, 1 while
  a call runs; BANKS, the start in DQ of each bank. The host writes a bank only when the
  kernel cannot be reading it: after the kernel has seen the CONTROL that switched away
  from it (SEEN), or while no call runs.
- STAGED: 1 when the host has put new parameter values in P[N_SLOTS:] (a live run's P is
  twice as long as the kernel's slots); the kernel copies them to P[:N_SLOTS] and its
  parameter locals at the start of its next frame, sets APPLIED to that frame, and STAGED to
  0. All values of one write hold from one frame on, on the hardware backend too, in the
  middle of the run's one call. The host stages the next write only after STAGED is 0.
- FIRED_AT: a flag per event, set by the kernel at each sampling frame (1: it fired); after
  them a count per event, of its firings while anything was sampled (`counts_at`).
- a bank: LIST_FIELDS numbers per list (its event, prescaler, phase, where its addresses are
  in DQ, how many), then each list's signal addresses, (source, index) pairs as the log's
  (codegen/image.py). A list is sampled when its event fires and the event's count modulo
  the prescaler is the phase: the kernel only reads a bank, and a list bound again keeps its
  phase (another client's new binding does not move it).

A row of DR: the frame, the list's number, the CONTROL it was sampled under, then the values,
in the list's order. The kernel writes the row, then WRITTEN: a reader takes the rows below
WRITTEN, and checks WRITTEN again after copying them (a row the kernel may have overwritten
meanwhile is dropped and counted, never read torn).
"""

from __future__ import annotations

__all__ = ["APPLIED", "BANKS", "CONTROL", "COUNT", "EVENT", "FIRED_AT", "FIRST", "HEAD", "IN_CALL",
           "LIST_FIELDS", "PHASE", "PRESCALER", "ROWS", "ROW_HEAD", "SEEN", "STAGED", "WRITTEN",
           "counts_at"]

CONTROL, ROWS, WRITTEN, SEEN = 0, 1, 2, 3
BANKS = 4  # DQ[4], DQ[5]: where bank 0 and bank 1 start
STAGED, APPLIED = 6, 7  # a parameter write staged (1), and the frame the last one held from
IN_CALL = 8  # 1 while the kernel runs a call (the host may wait for it to see a binding)
FIRED_AT = 12  # the events' flags, one each
HEAD = FIRED_AT  # (the header's size; the flags, then the banks, follow)
# a list's fields, from its start in a bank
EVENT, PRESCALER, PHASE, FIRST, COUNT = range(5)
LIST_FIELDS = 5
ROW_HEAD = 3  # DR[row, 0:3]: frame, list, CONTROL; its values follow


def counts_at(n_events: int) -> int:
    """Where in DQ the events' counts start (the banks start after them)."""
    return FIRED_AT + n_events
