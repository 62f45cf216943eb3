"""Restarts while the cell extrapolates: the service under a live robot, or the robot's RSI.

`teleweld pose-sim` welds and presses the footswitch at 20 s (the robot extrapolates by
itself, the welder's hand goes back across the box). At 26 s, in CASE:

* ``service``   -- `teleweld serve` is stopped (SIGINT) and started again on the same ports;
  the robot keeps sending with its correction held and its ``<Delay>`` counting (a robot
  whose late limit exceeds the service's start-up time)
* ``nodelay``   -- the same with a robot whose packets carry no ``<Delay>`` at all, though
  its configuration sends DEF_Delay: not answered by either service (it could be one still
  holding a correction; before that rule the restarted service's zero moved it 46 mm in Z
  in one cycle)
* ``kuka``      -- the same, but the robot stops RSI after 100 late replies in a row (its
  correction dropped) and is started again by the operator once the new service is up
  (IPOC 0, standing where it stopped)
* ``robot``     -- the service runs on; the robot restarts RSI as a KUKA does: silent 0.6 s,
  then IPOC 8, standing where it stopped, its correction dropped
* ``ipoc``      -- the robot's IPOC drops to 4 without any silence (a glitch; it still holds
  its correction)

The judge is where the robot stands (``motion``: ok is no per-cycle move beyond the 1 mm /
0.5 deg correction_step, a restart included) and finite replies; ``check`` looks at the
replies themselves, which after a genuine RSI restart start again from 0 by the robot's own
doing. Printed also: the robot's position change over the 20 cycles around the restart.

    .venv/bin/python benchmarks/attack_live/restart_mid_weld.py [service|nodelay|kuka|robot|ipoc]
"""

from __future__ import annotations

import re
import sys
import time

from live import (
    TimedRobot,
    brief,
    check_motion,
    check_replies,
    four_ms,
    free_ports,
    pose_sim,
    robot_figures,
    serve,
    show,
)

AT_S = 26.0
END_S = 40.0
DELAY = re.compile(rb"<Delay D=\"\d+\" ?/>")


def main() -> int:
    case = sys.argv[1] if len(sys.argv) > 1 else "service"
    ports = free_ports(4)
    restarts_service = case in ("service", "nodelay", "kuka")
    st = {"consec": 0, "seen": 0, "stopped": False, "up": not restarts_service}
    mark: dict[str, object] = {}

    def held(r):
        return [round(v, 3) for v in r.applied]

    def hook(k, r):
        t = r.clock
        st["consec"] = st["consec"] + 1 if r.late > st["seen"] else 0
        st["seen"] = r.late
        if case == "robot" and t >= AT_S and "k" not in mark:
            mark["k"], mark["held"] = k, held(r)
            time.sleep(0.6)
            r.origin, r.applied, r.ipoc, r.delay = r.position(), [0.0] * 6, 8, 0
        if case == "ipoc" and t >= AT_S and "k" not in mark:
            mark["k"], mark["held"] = k, held(r)
            r.ipoc = 4
        if case == "kuka" and st["consec"] >= 100 and not st["stopped"] and not st["up"]:
            st["stopped"], mark["k_stop"] = True, k
        if st["stopped"]:
            if not st["up"]:
                return False
            r.origin, r.applied = r.position(), [0.0] * 6
            r.ipoc, r.delay, st["stopped"] = 0, 0, False
        if case == "nodelay":
            return DELAY.sub(b"", r.packet())
        return None

    robot = TimedRobot(ports[0], 10**6, four_ms, until=END_S, hook=hook)
    summaries, events = [], []
    with serve(ports=ports) as s1:
        ps = pose_sim(s1, END_S + 1, presses=(20.0,))
        robot.start()
        while robot.clock < AT_S:
            time.sleep(0.01)
        if restarts_service:
            mark.setdefault("k", robot.k)
            mark.setdefault("held", held(robot))
            s1.stop()
        else:
            robot.join()
    summaries.append(brief(s1.summary))
    events += [e["message"][:100] for e in (s1.summary or {}).get("events", [])]
    if restarts_service:
        with serve(ports=ports) as s2:
            st["up"] = True
            mark["k_up"] = robot.k
            robot.join()
        summaries.append(brief(s2.summary))
        events += ["-- second service --"]
        events += [e["message"][:100] for e in (s2.summary or {}).get("events", [])]
    ps.wait(30)
    k = int(mark.get("k", 0))
    around = robot.positions[max(0, k - 10) : k + 10]
    return show(
        {
            "case": case,
            "restart_cycle": k,
            "held_at_restart": mark.get("held"),
            "k_robot_stopped": mark.get("k_stop"),
            "k_second_up": mark.get("k_up"),
            **robot_figures(robot),
            "move_around_restart_mm": [round(around[-1][i] - around[0][i], 3) for i in range(3)]
            if around
            else None,
            "motion": check_motion(robot),
            "check": check_replies(robot.replies),
            "services": summaries,
            "events": [e for e in events if "state" in e or "robot" in e or "--" in e][:12],
        }
    )


if __name__ == "__main__":
    sys.exit(main())
