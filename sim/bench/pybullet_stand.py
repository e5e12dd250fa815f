"""The same work as `bound bench sim`, in pybullet, for a side-by-side figure.

The A1 from pybullet_data stands under a joint PD at 1 kHz: each step reads
the 12 joint states and the robot's contact points, computes and applies 12
torques, and steps once. Prints one JSON object with per-step times (the
whole Python loop, and stepSimulation alone), microseconds.

    python pybullet_stand.py STEPS
"""
import json
import sys
import time

import pybullet as p
import pybullet_data

STAND_Q = (0.0, 0.67, -1.3)  # per leg, as bound's bench
KP, KD = 200.0, 4.0           # as bound's bench
WARMUP = 1000


def percentile(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main(steps):
    p.connect(p.DIRECT)
    p.setAdditionalSearchPath(pybullet_data.getDataPath())
    p.setGravity(0, 0, -9.81)
    p.setPhysicsEngineParameter(fixedTimeStep=0.001, numSubSteps=0, numSolverIterations=50,
                                enableConeFriction=0)
    p.loadURDF("plane.urdf")
    robot = p.loadURDF("a1/a1.urdf", [0, 0, 0.34], useFixedBase=False)
    joints = [j for j in range(p.getNumJoints(robot)) if p.getJointInfo(robot, j)[2] == p.JOINT_REVOLUTE]
    assert len(joints) == 12, joints
    q_des = [STAND_Q[k % 3] for k in range(12)]
    for j, q in zip(joints, q_des):
        p.resetJointState(robot, j, q)
    p.setJointMotorControlArray(robot, joints, p.VELOCITY_CONTROL, forces=[0.0] * 12)
    loop_us, step_us = [], []
    for k in range(WARMUP + steps):
        t0 = time.perf_counter()
        states = p.getJointStates(robot, joints)
        p.getContactPoints(bodyA=robot)
        tau = [max(-33.5, min(33.5, KP * (qd - s[0]) - KD * s[1])) for qd, s in zip(q_des, states)]
        p.setJointMotorControlArray(robot, joints, p.TORQUE_CONTROL, forces=tau)
        t1 = time.perf_counter()
        p.stepSimulation()
        t2 = time.perf_counter()
        if k >= WARMUP:
            loop_us.append((t2 - t0) * 1e6)
            step_us.append((t2 - t1) * 1e6)
    base_z = p.getBasePositionAndOrientation(robot)[0][2]
    print(json.dumps({
        "pybullet_version": p.getAPIVersion(),
        "steps": steps,
        "loop_us_p50": percentile(loop_us, 0.5),
        "loop_us_p99": percentile(loop_us, 0.99),
        "step_us_p50": percentile(step_us, 0.5),
        "step_us_p99": percentile(step_us, 0.99),
        "base_z_m": base_z,
    }))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10000)
