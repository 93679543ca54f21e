"""Load hexapod's URDF with two independent tools and report what they read.

Usage: check_urdf.py ROBOT.urdf REQUEST.json -> JSON on stdout:
- yourdfpy: for each requested joint configuration, every foot link's position in `body`;
- mujoco: total mass, each link's mass and inertia tensor in its own frame (as compiled), and
  the robot standing on a plane for the requested time with position actuators holding the
  requested pose: body height and each foot's normal force.

The request carries what URDF cannot say (motor gains, armature, friction, time step,
start height); the Rust test compares the answers with our kinematics and physics.
"""

import json
import sys

import mujoco
import numpy as np
import yourdfpy


def foot_positions(urdf_path, configurations):
    robot = yourdfpy.URDF.load(urdf_path)
    feet = []
    for configuration in configurations:
        robot.update_cfg(configuration)
        feet.append({leg: robot.get_transform(f"{leg}/foot", "body")[:3, 3].tolist() for leg in LEGS})
    return feet


def mujoco_model(urdf_path, request):
    spec = mujoco.MjSpec.from_file(urdf_path)
    # A URDF's root is fixed to the world; ours walks: give the body a free joint.
    body = spec.body("body")
    body.add_freejoint()
    body.pos = [0.0, 0.0, request["body_height"]]
    spec.option.timestep = request["dt"]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.1], friction=[request["friction"], 0.005, 0.0001])
    for geom in spec.geoms:
        geom.friction = [request["friction"], 0.005, 0.0001]
    for leg in LEGS:
        for index, joint_name in enumerate(JOINTS):
            joint = spec.joint(f"{leg}/{joint_name}")
            joint.armature = request["armature"]
            actuator = spec.add_actuator(name=f"{leg}/{joint_name}", target=f"{leg}/{joint_name}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            actuator.set_to_position(kp=request["stiffness"][index], kv=request["damping"][index])
            actuator.forcelimited = True
            actuator.forcerange = [-request["max_torque"][index], request["max_torque"][index]]
    return spec.compile()


def mass_properties(model):
    links = {}
    for i in range(1, model.nbody):
        body = model.body(i)
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, body.iquat)
        rotation = rotation.reshape(3, 3)
        inertia = rotation @ np.diag(body.inertia) @ rotation.T
        links[body.name] = {"mass": float(body.mass[0]), "centre_of_mass": body.ipos.tolist(), "inertia": inertia.tolist()}
    return {"total_mass": float(sum(model.body_mass)), "links": links}


def stand(model, request):
    data = mujoco.MjData(model)
    for leg in LEGS:
        for index, joint_name in enumerate(JOINTS):
            angle = request["pose"][leg][index]
            data.qpos[model.joint(f"{leg}/{joint_name}").qposadr[0]] = angle
            data.ctrl[model.actuator(f"{leg}/{joint_name}").id] = angle
    for _ in range(round(request["duration"] / request["dt"])):
        mujoco.mj_step(model, data)
    # MuJoCo fuses the fixed foot links into the tibias: a foot's contacts are its tibia's.
    leg_of_body = {model.body(f"{leg}/tibia").id: leg for leg in LEGS}
    forces = {leg: 0.0 for leg in LEGS}
    wrench = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        for geom in (contact.geom1, contact.geom2):
            leg = leg_of_body.get(model.geom_bodyid[geom])
            if leg is not None:
                mujoco.mj_contactForce(model, data, i, wrench)
                forces[leg] += float(wrench[0])  # the contact frame's x is the normal
    return {"body_height": float(data.qpos[2]), "foot_normal_force": forces}


LEGS = ["L1", "L2", "L3", "R1", "R2", "R3"]
JOINTS = ["body-coxa", "coxa-femur", "femur-tibia"]

if __name__ == "__main__":
    urdf_path, request_path = sys.argv[1], sys.argv[2]
    with open(request_path) as f:
        request = json.load(f)
    model = mujoco_model(urdf_path, request)
    print(json.dumps({
        "yourdfpy": {"feet": foot_positions(urdf_path, request["configurations"])},
        "mujoco": {**mass_properties(model), "standing": stand(model, request)},
    }))
