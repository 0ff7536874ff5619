# The default fleet of Montage: the two agents of the paper (Hartmann et al. 2020, §V-B, Fig. 2).
#
# Format montage.robots/1 (JSON Schema: planner.robots.fleet_json_schema()). Metres, radians,
# z up. Any number may be {ref: NAME, times: F, plus: M}: a length of the design the fleet is
# used for (planner.robots.schema.REFS), so the fleet reaches every target and the stock area
# of any design:
#   - the crane's hook covers the design's and the stock area's footprint with 3 m to spare,
#     and rises 4 m above the height where a carried element clears the highest one;
#   - the mobile robot's base drives 6 m around that footprint, and its lift rises to the
#     design's height (+0.5 m), so with the arm pointing up the gripper reaches 3.25 m above
#     the highest point.
#
# Speeds and accelerations (`velocity`, `acceleration`; m/s, rad/s, m/s², rad/s²) are those of
# real machines, taken at the slow end so that the construction time errs long:
#   - crane: flat-top tower crane data sheets (Liebherr 172 EC-B 8 Litronic, Potain MDT 219)
#     give a hoist of about 1 m/s with a few tonnes (faster empty), a trolley of 0-1 m/s
#     (60 m/min) and slewing of 0-0.8 rpm. The hook's x and y here stand for trolley and
#     slewing together: 0.8 rpm at 10 m radius is 0.84 m/s, so 0.8 m/s. Accelerations are
#     small because a crane ramps over 3-5 s to keep the hanging load from swinging.
#     The hoist's `power` is 22 kW, the smallest hoist gear of those cranes (22-45 kW): it
#     lifts 2.2 t at 1 m/s and slows heavier loads as power / (m g).
#   - mobile robot: heavy-payload omnidirectional platforms (KUKA KMP 1500: 1 m/s empty, less
#     loaded) drive at 0.5 m/s here; the lift is a forklift-style mast (0.2-0.3 m/s loaded);
#     the arm joints turn at 0.5 rad/s, under a third of a heavy industrial arm's axis speed
#     (KUKA KR 240 R2900: about 1.7 rad/s), because it carries a part at 2 m reach.
format: montage.robots/1
name: crane-and-mobile
description: >
  A crane with a 6-DoF hook (x, y, z, yaw and ±0.1 rad of roll and pitch) whose hoist rope
  hangs from above, and a mobile robot with a planar base (x, y, θ), a vertical lift and a
  two-joint arm that bends no further than 90° up or down.
robots:
  - name: crane
    role: crane
    base: {xyz: [0, 0, 0]}
    joints:
      - name: x
        type: prismatic
        axis: [1, 0, 0]
        limits: {lower: {ref: x_min, plus: -3.0}, upper: {ref: x_max, plus: 3.0}}
        home: {ref: stock_x}
        velocity: 0.8
        acceleration: 0.3
      - name: y
        type: prismatic
        axis: [0, 1, 0]
        limits: {lower: {ref: y_min, plus: -3.0}, upper: {ref: y_max, plus: 3.0}}
        home: {ref: stock_y}
        velocity: 0.8
        acceleration: 0.3
      - name: z
        type: prismatic
        axis: [0, 0, 1]
        limits: {lower: {ref: ground_z, plus: 0.05}, upper: {ref: clear_z, plus: 4.0}}
        home: {ref: clear_z, plus: 3.0}
        velocity: 1.0
        acceleration: 0.5
        power: 22000
      - name: yaw
        type: revolute
        axis: [0, 0, 1]
        limits: {lower: -3.1416, upper: 3.1416}
        weight: 0.5
        # A motorised hook rotator turns at 1-2 rpm.
        velocity: 0.15
        acceleration: 0.15
      - name: roll
        type: revolute
        axis: [1, 0, 0]
        limits: {lower: -0.1, upper: 0.1}
        # The hook's small tilts are slow: a tenth of a radian takes a second.
        velocity: 0.1
        acceleration: 0.1
      - name: pitch
        type: revolute
        axis: [0, 1, 0]
        limits: {lower: -0.1, upper: 0.1}
        velocity: 0.1
        acceleration: 0.1
    shapes:
      # The hook block; its lowest point is the tool-centre point that touches the element.
      - name: hook
        link: pitch
        type: capsule
        radius: 0.12
        length: 0.3
        origin: {xyz: [0, 0, 0.27]}
      # The hoist rope hangs straight down from the jib to the hook; it is long enough to
      # reach the jib from the hook's lowest position (the part above the jib meets nothing).
      - name: rope
        link: z
        type: capsule
        radius: 0.03
        length: {ref: height, plus: 12.0}
        origin: {xyz: [0, 0, {ref: height, times: 0.5, plus: 6.55}]}
    tool:
      link: pitch
      origin: {xyz: [0, 0, 0]}
      approach: [0, 0, -1]
      shapes: [hook]
      # Where the hook meets no face squarely (its ±0.1 rad of tilt; a voussoir stored as it is
      # built, its top 48° from level), the element hangs from a two-leg sling, the hook 0.4 m
      # above its top (slings of 1.5-2 m reach round a 0.5 m block at that height).
      sling: {drop: 0.4}
    allowed_collisions:
      - [hook, rope]

  - name: mobile
    role: mobile
    base: {xyz: [0, 0, {ref: ground_z}]}
    joints:
      - name: x
        type: prismatic
        axis: [1, 0, 0]
        limits: {lower: {ref: x_min, plus: -6.0}, upper: {ref: x_max, plus: 6.0}}
        home: {ref: stock_x}
        velocity: 0.5
        acceleration: 0.5
      - name: y
        type: prismatic
        axis: [0, 1, 0]
        limits: {lower: {ref: y_min, plus: -6.0}, upper: {ref: y_max, plus: 6.0}}
        home: {ref: y_min, plus: -3.0}
        velocity: 0.5
        acceleration: 0.5
      - name: theta
        type: revolute
        axis: [0, 0, 1]
        limits: {lower: -6.2832, upper: 6.2832}
        home: 1.5708
        weight: 0.5
        velocity: 0.5
        acceleration: 0.5
      # The carriage runs up a telescopic mast at the front of the chassis.
      - name: lift
        type: prismatic
        axis: [0, 0, 1]
        origin: {xyz: [0.5, 0, 0.55]}
        limits: {lower: 0.0, upper: {ref: height, plus: 0.5}}
        home: 0.5
        # Driving with empty hands between tasks (`travel` of lift, shoulder, wrist): lift
        # down, arm up, gripper folded back over the base; 2.3 m high, 0.9 m from the base
        # centre. A start for the path bounds, which optimise it.
        travel: 0.0
        velocity: 0.25
        acceleration: 0.25
      # Positive angles raise the arm; it bends no further than 90° up or down (§V-B).
      - name: shoulder
        type: revolute
        axis: [0, -1, 0]
        origin: {xyz: [0.2, 0, 0]}
        limits: {lower: -1.5708, upper: 1.5708}
        travel: 1.5
        velocity: 0.5
        acceleration: 0.5
      - name: wrist
        type: revolute
        axis: [0, -1, 0]
        origin: {xyz: [1.6, 0, 0]}
        limits: {lower: -1.5708, upper: 1.5708}
        travel: 1.5
        velocity: 0.5
        acceleration: 0.5
    shapes:
      # The chassis is a rounded slab: two capsules side by side (1.2 m long, 1.0 m wide, 0.5 m
      # high, 2 cm above the ground). Capsules are what the NLP keeps clear exactly.
      - name: chassis_left
        link: theta
        type: capsule
        radius: 0.25
        length: 0.7
        origin: {xyz: [0, 0.25, 0.27], rpy: [0, 1.5708, 0]}
      - name: chassis_right
        link: theta
        type: capsule
        radius: 0.25
        length: 0.7
        origin: {xyz: [0, -0.25, 0.27], rpy: [0, 1.5708, 0]}
      # The mast spans from the carriage down to the ground at any lift height (its part
      # below the chassis top is inside the chassis or under the ground, both allowed).
      - name: mast
        link: lift
        type: capsule
        radius: 0.1
        length: {ref: height, plus: 1.0}
        origin: {xyz: [0, 0, {ref: height, times: -0.5, plus: -0.5}]}
      - name: carriage
        link: lift
        type: sphere
        radius: 0.16
        origin: {xyz: [0.05, 0, 0]}
      - name: upper_arm
        link: shoulder
        type: capsule
        radius: 0.07
        length: 1.6
        origin: {xyz: [0.8, 0, 0], rpy: [0, 1.5708, 0]}
      # The gripper's fingertip is the tool-centre point at the capsule's tip.
      - name: gripper
        link: wrist
        type: capsule
        radius: 0.05
        length: 0.5
        origin: {xyz: [0.3, 0, 0], rpy: [0, 1.5708, 0]}
    tool:
      link: wrist
      origin: {xyz: [0.6, 0, 0]}
      approach: [1, 0, 0]
      shapes: [gripper]
    allowed_collisions:
      - [chassis_left, "@ground"]
      - [chassis_right, "@ground"]
      - [chassis_left, chassis_right]
      - [mast, "@ground"]
      - [mast, chassis_left]
      - [mast, chassis_right]
      - [mast, carriage]
      - [mast, upper_arm]
      - [carriage, chassis_left]
      - [carriage, chassis_right]
      - [carriage, upper_arm]
      - [upper_arm, gripper]
