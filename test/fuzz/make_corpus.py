"""Writes the seed corpora of the fuzz harnesses (run with Debian's python3, which has numpy and
torch from python3-numpy / python3-torch): python3 test/fuzz/make_corpus.py. The seeds are small
valid inputs; libFuzzer mutates them. test/data/pickle/ is a further pickle seed folder."""
import io
import os
import pickle
import zipfile

import numpy as np
import torch

here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def write(folder, name, data):
    with open(os.path.join(here, folder, name), "wb") as f:
        f.write(data)


def d3il(n, dtype=np.float64):
    t = np.arange(n * 3, dtype=dtype).reshape(n, 3) / 10
    return {"robot": {"des_c_pos": t, "c_pos": t[::-1].copy(), "gripper_width": np.zeros(n)},
            "context": {"mode": 3}}


for protocol in (2, 4):
    write("d3il", f"demo_p{protocol}.pkl", pickle.dumps(d3il(5), protocol=protocol))
write("d3il", "demo_f32.pkl", pickle.dumps(d3il(3, np.float32), protocol=4))
write("d3il", "demo_fortran.pkl", pickle.dumps(
    {"robot": {"des_c_pos": np.asfortranarray(np.ones((4, 3))), "c_pos": np.ones((4, 3))}}, protocol=4))
write("pickle", "mixed_p4.pkl", pickle.dumps(
    {"a": [1, 2.5, "s", b"b", None, True], "t": (1, (2,)), "i": np.int64(7), "f": np.float32(1.5),
     "big": 2**40, "neg": -3, "arr": np.arange(6, dtype=np.int32).reshape(2, 3)}, protocol=4))
write("pickle", "nested_p2.pkl", pickle.dumps([[[{"k": [1, 2]}]]], protocol=2))

buffer = io.BytesIO()
torch.save({"w": torch.arange(16, dtype=torch.float32), "step": 3}, buffer)
write("zip", "torch_save.pt", buffer.getvalue())
buffer = io.BytesIO()
with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as z:
    z.writestr("archive/data.pkl", b"\x80\x02}q\x00.")
    z.writestr("archive/data/0", bytes(range(256)))
    z.writestr("archive/version", b"3\n")
write("zip", "stored.zip", buffer.getvalue())

config_seeds = {
    "experiment.yaml": "name: e\ndefaults: [runtime/default, env/avoiding]\n"
                       "train: {steps: 10, lr: 1.0e-3}\nmethods:\n"
                       "  - {name: HCP, set: {sampler: {type: hcp, prefix_steps: 5}}}\n",
    "overrides.yaml": "name: o\nruntime: {seed: 1}\n\0runtime.seed=3\0train.steps=[1, 2]\0a.b.c=x",
    "anchors.yaml": "base: &b {x: 1, y: [1, 2]}\nother:\n  <<: *b\n  z: 'q'\nlist: [*b, *b]\n",
    "flow.yaml": "{a: {b: {c: [1, {d: 2}]}}, e: null, f: ~, g: 1e3, h: \"\\u00e9\"}\n",
}
for name, text in config_seeds.items():
    write("config", name, text.encode())
