#!/usr/bin/env python
"""Ours (s1, s2, s3 where registered) beside TSID and PlaCo on the peers' scenarios S1–S3,
in one run on one pinned core, with the ratios ours / peer.

    python benchmarks/peers.py [--rounds 3] [--core 1] [--json peers.json]

Needs the peers' environments (bash ../shared/peers/setup_envs.sh → /tmp/peers); without
them it says so and prints ours alone. See osc/bench/peers.py.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from osc.bench.peers import main

if __name__ == "__main__":
    sys.exit(main())
