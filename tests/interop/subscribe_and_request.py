#!/usr/bin/env python3
"""Interoperability check with an independent Zenoh client (eclipse-zenoh from PyPI).

Connects to a router, subscribes to one running agent's keys, validates every payload against
the committed JSON Schemas (schemas/json/), queries the map and goals, sends a goal request
and a malformed one and validates the replies. Prints one JSON summary line; exits non-zero
with a message on the first failure.

    python3 tests/interop/subscribe_and_request.py --connect tcp/127.0.0.1:7447 --chair chair-1

Needs: pip install eclipse-zenoh==1.10.2 jsonschema
"""

import argparse
import json
import pathlib
import sys
import threading
import time

import jsonschema
import zenoh

# key suffix -> schema file stem (schemas/src/json_schema.rs SCHEMA_OF_KEY)
SCHEMA_OF_KEY = {
    "state": "state",
    "cmd/user": "command",
    "cmd/assisted": "command",
    "cmd/safe": "command",
    "belief": "belief",
    "footprints": "footprints",
    "goals": "goals",
    "scan": "scan",
    "map": "map",
    "costmap": "costmap",
    "events": "event",
    "health": "health",
    "path": "path",
}
TELEMETRY = [k for k in SCHEMA_OF_KEY if k != "map"]


def fail(message):
    print(f"interop failure: {message}", file=sys.stderr)
    sys.exit(1)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--connect", required=True)
    parser.add_argument("--chair", required=True)
    parser.add_argument("--schemas", default=str(pathlib.Path(__file__).resolve().parents[2] / "schemas" / "json"))
    parser.add_argument("--timeout", type=float, default=20.0)
    args = parser.parse_args()

    schemas = {}
    for path in pathlib.Path(args.schemas).glob("*.schema.json"):
        schemas[path.name[: -len(".schema.json")]] = json.loads(path.read_text())

    def validate(what, schema_name, payload):
        try:
            value = json.loads(payload)
        except ValueError as e:
            fail(f"{what}: not JSON ({e}): {payload[:200]!r}")
        try:
            jsonschema.validate(value, schemas[schema_name])
        except jsonschema.ValidationError as e:
            fail(f"{what}: does not match {schema_name}.schema.json: {e.message}")
        return value

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([args.connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    prefix = f"wheelchair/{args.chair}/"
    counts = {}
    errors = []
    lock = threading.Lock()
    all_seen = threading.Event()

    kept = {}  # suffix -> the first few payloads, validated after the run

    def on_sample(sample):
        # keep the callback cheap: it runs on the session's receive path, in front of replies
        suffix = str(sample.key_expr)[len(prefix):]
        if suffix not in SCHEMA_OF_KEY:
            return
        with lock:
            counts[suffix] = counts.get(suffix, 0) + 1
            if counts[suffix] <= 5:
                kept.setdefault(suffix, []).append(sample.payload.to_bytes())
            if all(k in counts for k in TELEMETRY):
                all_seen.set()

    with zenoh.open(config) as session:
        subscriber = session.declare_subscriber(prefix + "**", on_sample)  # keep it declared
        # the agent declares its liveliness token after its queryables: once the token is
        # visible, requests have somewhere to go
        alive = threading.Event()
        token_subscriber = session.liveliness().declare_subscriber(
            prefix + "alive", lambda sample: alive.set(), history=True)
        if not alive.wait(args.timeout):
            fail(f"no liveliness token {prefix}alive within {args.timeout} s")
        # an event for certain: a refused request is published on `events`
        def ask(key, body):
            replies = list(session.get(prefix + key, payload=body, timeout=5.0))
            if len(replies) != 1:
                fail(f"{key}: expected one reply, got {len(replies)}")
            reply = replies[0]
            if reply.ok is None:
                fail(f"{key}: error reply {reply.err.payload.to_string()}")
            return reply.ok.payload.to_bytes()

        deadline = time.monotonic() + args.timeout
        asked = False
        while not all_seen.wait(0.1):
            if not asked:
                ask("ctl/goals", json.dumps({"op": "remove", "id": "no-such-goal"}))
                asked = True
            if time.monotonic() > deadline:
                fail(f"not every key arrived within {args.timeout} s: {sorted(counts)}")
        with lock:
            samples = {k: list(v) for k, v in kept.items()}
        validators = {name: jsonschema.Draft202012Validator(schema) for name, schema in schemas.items()}
        for suffix, payloads in samples.items():
            for payload in payloads:
                error = jsonschema.exceptions.best_match(
                    validators[SCHEMA_OF_KEY[suffix]].iter_errors(json.loads(payload)))
                if error is not None:
                    errors.append(f"{prefix}{suffix}: {error.message}")
        if errors:
            fail("; ".join(errors[:5]))

        validate("map", "map", ask("map", None))
        validate("goals", "goals", ask("goals", None))
        added = validate("ctl/goals reply", "control_reply",
                         ask("ctl/goals", json.dumps({"op": "add", "id": "py-goal", "pose": [3.0, 2.0, 0.5]})))
        if not added["ok"] or not any(g["id"] == "py-goal" for g in added["goals"]["goals"]):
            fail(f"goal request not accepted: {added}")
        bad = validate("ctl/goals reply", "control_reply", ask("ctl/goals", '{"op": "add", "id": '))
        if bad["ok"] or "malformed JSON" not in bad.get("error", ""):
            fail(f"malformed request not refused as such: {bad}")
        print(json.dumps({"ok": True, "counts": counts, "zenoh": zenoh.__version__ if hasattr(zenoh, "__version__") else "?"}))


if __name__ == "__main__":
    main()
