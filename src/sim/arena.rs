//! What a simulator can tell the viewer about the space the robot drives in: the floor and the
//! outlines of walls and obstacles, in the robot's **initial frame** (the frame every path is
//! drawn in), so that nothing outside the simulator needs to know the world frame.

use glam::DVec2;

/// The arena, initial frame. CoppeliaSim scenes have none (odolab cannot read their geometry).
#[derive(Debug, Clone, PartialEq)]
pub struct Arena {
    /// The corners of the free floor inside the walls, in order around it (a world-aligned
    /// rectangle, rotated here by the robot's start heading); None on an open floor.
    pub floor: Option<[DVec2; 4]>,
    /// Closed outlines (last point = first) of the walls and obstacles.
    pub outlines: Vec<Vec<DVec2>>,
}
