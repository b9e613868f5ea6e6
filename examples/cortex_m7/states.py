"""The recorded states the Cortex-M7 example firmware embeds (states.S): the cross-target tests' states
(tests/harness/test_cross.py: the tick benchmark's sequence about the nominal posture, seed 4, a random
stance set every STANCE_TICKS ticks), the first PER_SET ticks of each of its two stance sets.

    python examples/cortex_m7/states.py OUT.bin [PER_SET]     (default 4: 8 states)

OUT.bin has the format of sim_harness/bench/tick.py write_states, which sim_harness/embedded/torque_driver.c
reads on the host: the test runs the same file there for the reference torques."""
import sys

from sim_harness import oracle as R
from sim_harness.bench import tick as B

ROBOT = "towr_isir"
T = 2 * B.STANCE_TICKS   # test_cross's sequence: two stance sets


def main(argv: list[str]) -> int:
    if len(argv) not in (1, 2) or (len(argv) == 2 and not argv[1].isdigit()):
        print("usage: states.py OUT.bin [PER_SET]", file=sys.stderr)
        return 2
    per_set = int(argv[1]) if len(argv) == 2 else 4
    if not 1 <= per_set <= B.STANCE_TICKS:
        print(f"states.py: PER_SET must be 1..{B.STANCE_TICKS}, not {per_set}", file=sys.stderr)
        return 2
    cm = R.load_control_model(ROBOT)
    seq = B.states(cm, T, seed=4)
    sets = B.stance_sets(len(cm.contacts), T, seed=4, every=True)
    m0 = R.measure(cm, *seq[0])
    ticks = [k0 + k for k0 in range(0, T, B.STANCE_TICKS) for k in range(per_set)]
    B.write_states(argv[0], [seq[k] for k in ticks], m0.com, len(cm.wheel_v), sets[ticks], cm.minimal)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
