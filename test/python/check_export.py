"""Loads the archives written by `hcp export` with Python's torch.jit.load and checks them against
the values the C++ eager policy produced (fixture.json, written by the hidden Catch test
"python fixture"): first the aten archive, which needs nothing but torch; then the hcp_ops archive,
which without libhcp_ops.so must fail naming hcp's operator, and after torch.ops.load_library
must reproduce the same actions.
Usage: check_export.py FIXTURE_DIR LIBHCP_OPS.so"""
import json
import os
import sys

import torch


def tensor(entry):
    return torch.tensor(entry["values"], dtype=torch.float64).reshape(entry["shape"])


def check(archive, fixture, kernels):
    extra = {"metadata.json": "", "config.json": ""}
    policy = torch.jit.load(archive, _extra_files=extra)
    meta = json.loads(extra["metadata.json"])
    assert meta["format"] == "hcp-policy", meta["format"]
    assert meta["kernels"] == kernels, (meta["kernels"], kernels)
    obs = {key: tensor(value).float() for key, value in fixture["obs"].items()}
    noise = tensor(fixture["noise"]).float()
    expected = tensor(fixture["expected_action"]).float()
    with torch.no_grad():
        action = policy.predict_action(obs, noise)
        assert list(action.shape) == [expected.shape[0], meta["n_action_steps"], meta["action_dim"]]
        diff = (action - expected).abs().max().item()
        assert diff <= 1e-5, f"{archive}: Python's result differs from the C++ eager policy by {diff}"
        own = policy.predict_action(obs, None)
        assert own.shape == action.shape and torch.isfinite(own).all()
    missing = dict(obs)
    del missing["state"]
    try:
        policy.predict_action(missing, None)
        raise AssertionError("no error for a missing key")
    except torch.jit.Error as error:
        assert "observation key 'state' is missing" in str(error), str(error)
    return diff


def main(folder, library):
    fixture = json.load(open(os.path.join(folder, "fixture.json")))
    plain = check(os.path.join(folder, "policy_aten.pt"), fixture, "aten")
    fast_archive = os.path.join(folder, "policy.pt")
    try:
        torch.jit.load(fast_archive)
        raise AssertionError("an hcp_ops archive loaded without libhcp_ops.so")
    except RuntimeError as error:
        assert "hcp::conv1d" in str(error) or "hcp::mish" in str(error), str(error)
    torch.ops.load_library(library)
    fast = check(fast_archive, fixture, "hcp_ops")
    print(f"python torch {torch.__version__}: the aten archive loads and equals the C++ eager policy "
          f"(max |difference| {plain:.3g}); the hcp_ops archive is refused without "
          f"{os.path.basename(library)}, and with it equals the eager policy (max |difference| "
          f"{fast:.3g}); a missing key raises")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
