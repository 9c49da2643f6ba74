#!/usr/bin/env python3
"""Reads a scraper-sim MCAP export with the `mcap` package (an independent reader) and prints
what the Rust tests check, as one JSON object:

- per channel: schema name and encodings, whether the schema is a JSON Schema object, the
  message count, whether every message's fields are in its schema, and a sha256 over the
  messages (log time and bytes, in file order: two exports of one run compare equal);
- the event kinds and how many of each;
- the metadata records;
- with --csv FILE: every tick's values compared bit for bit with the CSV row of the same tick.

    .venv/bin/python tests/mcap_read.py OUT.mcap [--csv RUN.csv]
"""
import argparse
import csv
import hashlib
import json
import struct
import sys

from mcap.reader import make_reader

# (channel, path in the message) -> CSV column. Paths: a key, or ("drives", d, key).
SAMPLE = {"m_gn_nm": "m_gn_meas_nm", "m_gp_nm": "m_gp_meas_nm", "v_n_m_s": "v_n_meas_m_s",
          "i0_a": "i0_meas_a", "i1_a": "i1_meas_a", "i2_a": "i2_meas_a"}
TRUTH = {k: k for k in ["k_z", "f_max_n", "f_min_n", "me0_nm", "me1_nm", "me2_nm",
                        "w0_rad_s", "w1_rad_s", "w2_rad_s", "fault"]}
DRIVE = {"current_a": "i{d}_a", "motor_speed_rad_s": "w{d}_rad_s", "contactor": "contactor{d}",
         "trip": "trip{d}"}


def same(json_value, csv_text):
    """Bit for bit: floats by their IEEE bytes (so -0.0 differs from 0.0), the rest as text."""
    if isinstance(json_value, float):
        try:
            return struct.pack("<d", json_value) == struct.pack("<d", float(csv_text))
        except ValueError:
            return False
    return str(json_value) == csv_text


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mcap")
    ap.add_argument("--csv")
    args = ap.parse_args()
    out = {"channels": {}, "event_kinds": {}, "metadata": {}, "compared": 0, "mismatch_count": 0, "mismatches": [],
           "log_time_is_sample_time": True}
    by_tick = {}
    with open(args.mcap, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        out["library"] = header.library
        summary = reader.get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            try:
                s = json.loads(schema.data)
                is_schema = s.get("type") == "object" and isinstance(s.get("properties"), dict)
            except ValueError:
                is_schema = False
            out["channels"][ch.topic] = {
                "schema": schema.name, "schema_encoding": schema.encoding,
                "message_encoding": ch.message_encoding, "json_schema": is_schema,
                "count": 0, "fields_in_schema": True, "_schema": s if is_schema else {},
                "_sha": hashlib.sha256()}
        out["chunk_compression"] = sorted({c.compression for c in summary.chunk_indexes})
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            c = out["channels"][channel.topic]
            c["count"] += 1
            c["_sha"].update(struct.pack("<Q", message.log_time) + message.data)
            m = json.loads(message.data)
            if not set(m) <= set(c["_schema"].get("properties", {})):
                c["fields_in_schema"] = False
            if channel.topic == "/scraper/events":
                out["event_kinds"][m["kind"]] = out["event_kinds"].get(m["kind"], 0) + 1
            if channel.topic == "/scraper/samples" and message.log_time != m["sim_time_ns"]:
                out["log_time_is_sample_time"] = False
            if channel.topic in ("/scraper/samples", "/scraper/truth", "/scraper/status"):
                by_tick.setdefault(m["tick"], {})[channel.topic] = m
        for record in reader.iter_metadata():
            out["metadata"][record.name] = dict(record.metadata)
    for c in out["channels"].values():
        c["sha256"] = c.pop("_sha").hexdigest()
        c.pop("_schema")
    if args.csv:
        with open(args.csv, newline="") as f:
            for row in csv.DictReader(f):
                tick = int(row["tick"])
                msgs = by_tick.get(tick)
                if msgs is None:
                    out["mismatch_count"] += 1
                    out["mismatches"].append(f"tick {tick}: no messages")
                    continue
                s, t, st = msgs["/scraper/samples"], msgs["/scraper/truth"], msgs["/scraper/status"]
                checks = [(f"samples.{k}", s[k], col) for k, col in SAMPLE.items()]
                checks += [(f"truth.{k}", t[k], col) for k, col in TRUTH.items()]
                checks.append(("samples.sim_time_ns", s["sim_time_ns"] / 1e9, "t_s"))
                checks.append(("status.run_state", st["run_state"], "run_state"))
                for d, drive in enumerate(st["drives"]):
                    checks += [(f"status.drives[{d}].{k}", drive[k], col.format(d=d))
                               for k, col in DRIVE.items()]
                for name, value, col in checks:
                    out["compared"] += 1
                    if same(value, row[col]):
                        continue
                    out["mismatch_count"] += 1
                    if len(out["mismatches"]) < 10:
                        out["mismatches"].append(f"tick {tick}: {name} = {value!r}, CSV {col} = {row[col]}")
                del by_tick[tick]
        out["ticks_not_in_csv"] = len(by_tick)
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main()
