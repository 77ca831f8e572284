# MoveIt planning scene (moveit_msgs/PlanningScene as YAML): the shelf's upper board and a box on it.
name: ur5_shelf
robot_model_name: ur5
world:
  collision_objects:
    - id: upper_board
      header: {frame_id: world}
      pose:
        position: {x: 0.55, y: 0.05, z: 0.62}
        orientation: {x: 0.0, y: 0.0, z: 0.1305262, w: 0.9914449}
      primitives:
        - {type: box, dimensions: [0.30, 0.70, 0.03]}
      primitive_poses:
        - {position: {x: 0, y: 0, z: 0}, orientation: {x: 0, y: 0, z: 0, w: 1}}
    - id: crate
      header: {frame_id: world}
      primitives:
        - {type: box, dimensions: [0.12, 0.12, 0.12]}
      primitive_poses:
        - position: {x: 0.52, y: -0.22, z: 0.70}
          orientation: {x: 0.0, y: 0.0, z: 0.3826834, w: 0.9238795}
