//! Serial-chain kinematics in `f64` for gravity torques (the controller's
//! estimate and the true value used for static initial states) and for the
//! link-side inertia about a joint axis.

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::model::{Joints, NJ};

/// Where joint `j` sits: `offset` is the rotor body's pose in link `j-1`'s
/// frame (the world for `j = 0`); the joint turns about `axis` through
/// `pivot`, both in the rotor frame.
#[derive(Clone, Debug)]
pub(crate) struct JointFrame {
    pub offset: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub pivot: Point3<f64>,
}

/// A body's mass, centre of mass and inertia in the frame of the link it
/// moves with (`None`: fixed to the world).
#[derive(Clone, Debug)]
pub(crate) struct MassPoint {
    pub link: Option<usize>,
    pub com: Point3<f64>,
    pub mass: f64,
    pub inertia: Matrix3<f64>,
    pub name: String,
}

/// Masses on a serial chain of four revolute joints.
#[derive(Clone, Debug)]
pub(crate) struct GravityModel {
    frames: [JointFrame; NJ],
    points: Vec<MassPoint>,
}

impl GravityModel {
    pub fn new(frames: [JointFrame; NJ], points: Vec<MassPoint>) -> Self {
        GravityModel { frames, points }
    }

    /// World pose of every link frame at link angles `q`.
    pub fn link_poses(&self, q: &Joints) -> [Isometry3<f64>; NJ] {
        let mut out = [Isometry3::identity(); NJ];
        let mut parent = Isometry3::identity();
        for (j, f) in self.frames.iter().enumerate() {
            let to_pivot = Translation3::from(f.pivot.coords);
            let rot = UnitQuaternion::from_axis_angle(&f.axis, q[j]);
            let turn = to_pivot * rot * to_pivot.inverse();
            out[j] = parent * f.offset * turn;
            parent = out[j];
        }
        out
    }

    /// World axis and a world point on the axis of every joint.
    fn axes(&self, poses: &[Isometry3<f64>; NJ]) -> [(Vector3<f64>, Point3<f64>); NJ] {
        std::array::from_fn(|j| {
            let f = &self.frames[j];
            (poses[j].rotation * f.axis.into_inner(), poses[j] * f.pivot)
        })
    }

    /// Joint torques that hold the arm static against gravity `g` at `q`.
    pub fn holding_torque(&self, q: &Joints, g: &[f64; 3]) -> Joints {
        let g = Vector3::new(g[0], g[1], g[2]);
        let poses = self.link_poses(q);
        let axes = self.axes(&poses);
        let mut tau = [0.0; NJ];
        for p in &self.points {
            let Some(l) = p.link else { continue };
            let c = poses[l] * p.com;
            for j in 0..=l {
                let (a, o) = axes[j];
                tau[j] -= p.mass * g.dot(&a.cross(&(c - o)));
            }
        }
        tau
    }

    /// Moment of inertia about joint `j` of all bodies distal to it.
    pub fn inertia_about_joint(&self, j: usize, q: &Joints) -> f64 {
        let poses = self.link_poses(q);
        let (a, o) = self.axes(&poses)[j];
        let mut total = 0.0;
        for p in &self.points {
            let Some(l) = p.link else { continue };
            if l < j {
                continue;
            }
            let c = poses[l] * p.com;
            let r = a.cross(&(c - o));
            let rot = poses[l].rotation.to_rotation_matrix().into_inner();
            let world_inertia = rot * p.inertia * rot.transpose();
            total += p.mass * r.norm_squared() + a.dot(&(world_inertia * a));
        }
        total
    }
}
