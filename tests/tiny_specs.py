"""Batch specs small enough for tests: real Embree renders of cornell at 24x16."""


def tiny_cornell(seeds=(0,)) -> str:
    return f"""
scenes = ["cornell"]
backends = ["embree"]
methods = ["restir", "bitterli2020"]
seeds = [{", ".join(str(s) for s in seeds)}]
frames = 2
resolution = [24, 16]
[reference]
spp = 16
"""
