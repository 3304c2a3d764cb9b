"""Drives a real coordinator (and the worker serving it) through the Python client that
openapi-python-client generates from api.yaml, unedited: creates a sweep from the typed
definition model, watches it finish, and reads its status, trials, one trial in full, the summary,
the claims, a figure and the CSV. Every parsed response must be a model (not None) and carry no
field the contract does not declare (a model's `additional_properties` stays empty).

    python smoke.py --url http://127.0.0.1:8080 [--token ADMIN_TOKEN]

with the generated package `waddington_client` importable. Exits non-zero on the first failure.
"""

import argparse
import csv
import io
import sys
import time

import attrs

from waddington_client import AuthenticatedClient, Client
from waddington_client.api.results import get_claims, get_episodes_csv, get_figure, get_summary
from waddington_client.api.service import health
from waddington_client.api.sweeps import create_sweep, get_sweep, list_trials
from waddington_client.api.trials import get_trial
from waddington_client.models import (
    BallPreset,
    Cells,
    CurriculumPreset,
    Error,
    Hypothesis,
    HypothesisExpect,
    HypothesisPairedBy,
    HypothesisTest,
    SweepDefinition,
    Tactile,
)
from waddington_client.types import Unset


def undeclared(value, at="body"):
    """The paths of fields in a parsed response that the contract does not declare."""
    found = []
    if attrs.has(type(value)):
        extra = getattr(value, "additional_properties", {})
        found += [f"{at}.{key}" for key in extra]
        for field in attrs.fields(type(value)):
            if field.name != "additional_properties":
                found += undeclared(getattr(value, field.name), f"{at}.{field.name}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            found += undeclared(item, f"{at}[{i}]")
    return found


def parsed(name, response, status=200):
    """The response's model, checked: the status expected, a model, every field declared."""
    if response.status_code != status:
        sys.exit(f"{name}: status {int(response.status_code)}, expected {status}: {response.content[:500]!r}")
    model = response.parsed
    if model is None or isinstance(model, Error):
        sys.exit(f"{name}: the client did not parse the response: {response.content[:500]!r}")
    extra = undeclared(model)
    if extra:
        sys.exit(f"{name}: fields the contract does not declare: {', '.join(extra)}")
    return model


def main():
    args = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    args.add_argument("--url", required=True)
    args.add_argument("--token", help="the admin token, when the coordinator has one")
    args.add_argument("--timeout-s", type=float, default=600)
    opts = args.parse_args()
    client = AuthenticatedClient(base_url=opts.url, token=opts.token) if opts.token else Client(base_url=opts.url)

    parsed("GET /healthz", health.sync_detailed(client=client))

    definition = SweepDefinition(
        name="python client smoke",
        curricula=[CurriculumPreset.C1, CurriculumPreset.C2],
        tactile=[Tactile.NONE],
        objects=[BallPreset.O1],
        seeds=2,
        episodes=4,
        steps_per_episode=50,
        hypotheses=[
            Hypothesis(
                id="c1-turns-more",
                says="C1 turns the ball more than C2 in episodes 3-4.",
                test=HypothesisTest.PAIRED_T,
                metric="rotations",
                episodes=[3, 4],
                compare=[Cells(curriculum="C1", tactile=Tactile.NONE), Cells(curriculum="C2", tactile=Tactile.NONE)],
                paired_by=HypothesisPairedBy.SEED,
                expect=HypothesisExpect.GREATER,
            )
        ],
    )
    created = parsed("POST /api/sweeps", create_sweep.sync_detailed(client=client, body=definition), status=201)
    sweep_id = created.id
    print(f"created sweep {sweep_id}: {created.trials} trial(s)")

    deadline = time.monotonic() + opts.timeout_s
    while True:
        status = parsed("GET /api/sweeps/{id}", get_sweep.sync_detailed(sweep_id, client=client))
        if status.state.value in ("done", "failed", "cancelled"):
            break
        if time.monotonic() > deadline:
            sys.exit(f"sweep {sweep_id} did not end within {opts.timeout_s} s: {status.state.value}")
        time.sleep(0.5)
    if status.state.value != "done":
        sys.exit(f"sweep {sweep_id} ended {status.state.value}")
    print(f"sweep {sweep_id} done: {status.episodes_done} of {status.episodes_total} episodes")

    trials = parsed("GET /api/sweeps/{id}/trials", list_trials.sync_detailed(sweep_id, client=client)).trials
    assert len(trials) == 4, trials
    trial = parsed("GET /api/trials/{id}", get_trial.sync_detailed(trials[0].id, client=client))
    spec = trial.spec
    assert spec.curriculum.id == "C1" and len(spec.curriculum.phases) == 2, spec.curriculum
    assert spec.episodes == 4 and spec.steps_per_episode == 50, (spec.episodes, spec.steps_per_episode)
    assert trial.episodes_stored == 4 and trial.state.value == "done", trial
    print(f"trial {trial.id}: {spec.curriculum.id}, {spec.tactile.value}, ball {spec.object_.id}, seed {spec.seed}")

    summary = parsed("GET /api/sweeps/{id}/summary", get_summary.sync_detailed(sweep_id, client=client))
    claims = parsed("GET /api/sweeps/{id}/claims", get_claims.sync_detailed(sweep_id, client=client))
    claim = claims.claims[0]
    assert claim.id == "c1-turns-more" and claim.n == 2, claim
    print(f"claim {claim.id}: {claim.verdict.value} at n = {claim.n} seeds per cell")

    figure = get_figure.sync_detailed(sweep_id, "waddington.svg", client=client)
    assert figure.status_code == 200, figure.status_code
    svg = figure.parsed.payload.read()
    assert b"<svg" in svg[:500], svg[:200]

    csv_response = get_episodes_csv.sync_detailed(sweep_id, client=client)
    assert csv_response.status_code == 200, csv_response.status_code
    rows = list(csv.DictReader(io.StringIO(csv_response.content.decode())))
    assert len(rows) == 16 and {row["episode"] for row in rows} == {"1", "2", "3", "4"}, rows
    print(f"summary, claims, a {len(svg)}-byte figure and {len(rows)} CSV rows read; every field declared")


if __name__ == "__main__":
    main()
