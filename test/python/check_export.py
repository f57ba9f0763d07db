"""Loads an archive written by `hcp export` with Python's torch.jit.load and checks it against
the values the C++ eager policy produced (fixture.json, written by the hidden Catch test
"python fixture"). Usage: check_export.py POLICY.pt FIXTURE.json"""
import json
import sys

import torch


def tensor(entry):
    return torch.tensor(entry["values"], dtype=torch.float64).reshape(entry["shape"])


def main(archive, fixture_path):
    extra = {"metadata.json": "", "config.json": ""}
    policy = torch.jit.load(archive, _extra_files=extra)
    meta = json.loads(extra["metadata.json"])
    assert meta["format"] == "hcp-policy", meta["format"]
    fixture = json.load(open(fixture_path))
    obs = {key: tensor(value).float() for key, value in fixture["obs"].items()}
    noise = tensor(fixture["noise"]).float()
    expected = tensor(fixture["expected_action"]).float()
    with torch.no_grad():
        action = policy.predict_action(obs, noise)
        assert list(action.shape) == [expected.shape[0], meta["n_action_steps"], meta["action_dim"]]
        diff = (action - expected).abs().max().item()
        assert diff <= 1e-5, f"Python's result differs from the C++ eager policy by {diff}"
        own = policy.predict_action(obs, None)
        assert own.shape == action.shape and torch.isfinite(own).all()
    missing = dict(obs)
    del missing["state"]
    try:
        policy.predict_action(missing, None)
        raise AssertionError("no error for a missing key")
    except torch.jit.Error as error:
        assert "observation key 'state' is missing" in str(error), str(error)
    print(f"python torch {torch.__version__}: {archive} loads; predict_action equals the C++ eager "
          f"policy (max |difference| {diff:.3g}); a missing key raises")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
