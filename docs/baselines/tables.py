"""docs/BASELINES.md's tables from the JSON lines of cells.sh: python tables.py cells.jsonl"""

import json
import sys

NAMES = {"oracle": "mpc (oracle)"}
COLUMNS = "| scenario | controller | cost | settling [s] | peak τ [N·m] | peak tip [m] | tip RMS tail [m] | step median / p99 [µs] | data samples |"


def fmt(v, spec):
    return "never" if v is None else format(v, spec)


def main(path):
    cells = [json.loads(line) for line in open(path)]
    for plant in ("fe", "mujoco"):
        print(f"\n### {plant}\n")
        print(COLUMNS)
        print("|" + "---|" * 9)
        for c in cells:
            if c["plant"] != plant:
                continue
            o, name = c["out"], NAMES.get(c["name"], c["name"])
            if "error" in o:
                print(f"| {c['scenario']} | {name} | {o['error']} |||||||")
                continue
            print(
                f"| {c['scenario']} | {name} | {o['cost']:.1f} | {fmt(o['settling_time'], '.2f')} "
                f"| {o['max_torque']:.3g} | {o['max_tip_deflection']:.3g} | {o['tip_rms_tail']:.2e} "
                f"| {o['controller_step_us']:.1f} / {o['controller_step_p99_us']:.0f} | {o['data_samples']} |"
            )


if __name__ == "__main__":
    main(sys.argv[1])
