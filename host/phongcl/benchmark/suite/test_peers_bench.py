"""Peers on the headline case (16 point lights, local viewer, R and H): NumPy, Numba, Dr.Jit.
Each is checked against phongcl.reference before it is timed (the check raises on disagreement)."""
import pytest

from phongcl.benchmark.measure import peer_case as run_peer
from phongcl.benchmark.peers import PeerUnavailable


def test_peer(benchmark, peer_case, rounds, device):
    name, case = peer_case
    benchmark.group = "peers"
    try:
        run_peer(benchmark, name, case, rounds, device=device)
    except PeerUnavailable as exc:
        pytest.skip(str(exc))
