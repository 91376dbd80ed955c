"""A pyxcp master that measures with DAQ lists (tests/xcp/test_daq.py), in a process of its
own: the lists come as JSON in BLOCKC_DAQ (event, prescaler, signals by name and address);
it connects, lets pyxcp allocate, write and start them, records every sample for `seconds`,
stops, disconnects and prints each list's samples as JSON: the names of its columns (pyxcp
orders a list's values as it packs them into ODTs), and its rows (the slave's timestamp in ns
as pyxcp decodes it, then the values)."""

import json
import os
import time

from pyxcp.cmdline import ArgumentParser
from pyxcp.daq_stim import DaqList, DaqOnlinePolicy

spec = json.loads(os.environ["BLOCKC_DAQ"])
lists = [DaqList(name=f"list{i}", event_num=s["event"], stim=False, enable_timestamps=True,
                 measurements=[(name, address, 0, "F64") for name, address in s["signals"]],
                 priority=0, prescaler=s["prescaler"]) for i, s in enumerate(spec["lists"])]


class Recorder(DaqOnlinePolicy):
    def __init__(self, daq_lists):
        super().__init__(daq_lists)
        self.rows = {i: [] for i in range(len(daq_lists))}

    def initialize(self):
        pass

    def finalize(self):
        pass

    def on_daq_list(self, daq_list, timestamp0, timestamp1, payload):
        self.rows[daq_list].append([timestamp1, *payload])


recorder = Recorder(lists)
with ArgumentParser(description="blockc's DAQ test master").run(policy=recorder) as xcp:
    xcp.connect()
    recorder.setup()
    recorder.start()
    time.sleep(spec["seconds"])
    recorder.stop()
    xcp.disconnect()
print(json.dumps([{"names": [h[0] for h in daq_list.headers], "rows": recorder.rows[i]}
                  for i, daq_list in enumerate(lists)]))
