//! The arm's model file: an MJCF document read by both Rapier (through
//! `rapier3d-mjcf`) and MuJoCo.
//!
//! The physical structure and every physical number come from the standard
//! MJCF elements; what the *controller* believes (its gravity, spring and
//! stiction estimates, gains and rates) comes from the file's `<custom>`
//! section. See `data/biorob.xml` for the layout this module expects.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Point3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_mjcf::mjcf_rs::model::{BodyId, Model};
use rapier3d_mjcf::mjcf_rs::{self, body::JointType};
use rapier3d_mjcf::{MjcfLoaderOptions, MjcfRobot};
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::gravity::{GravityModel, JointFrame, MassPoint};

/// Number of joints of the arm.
pub const NJ: usize = 4;

/// One value per joint.
pub type Joints = [f64; NJ];

/// The path of the model shipped with the project, `data/biorob.xml` at
/// the repository root.
pub fn default_model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/biorob.xml")
}

/// Physical parameters of one series-elastic joint, as read from the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointParams {
    /// Unit rotation axis in the rotor body's frame.
    pub axis: [f64; 3],
    /// Reflected rotor inertia (`armature` of `motor<i>`), kg m^2.
    pub armature: f64,
    /// Motor viscous friction (`damping` of `motor<i>`), N m s/rad.
    pub motor_damping: f64,
    /// Motor Coulomb friction (`frictionloss` of `motor<i>`), N m.
    pub motor_friction: f64,
    /// Series spring stiffness (`stiffness` of `spring<i>`), N m/rad.
    pub stiffness: f64,
    /// Spring damping (`damping` of `spring<i>`), N m s/rad.
    pub spring_damping: f64,
    /// Motor-side hard stops (`range` of `motor<i>`), rad.
    pub motor_range: [f64; 2],
    /// Spring deflection stops (`range` of `spring<i>`), rad.
    pub spring_range: [f64; 2],
    /// Link-side end stops (`range` of the fixed tendon `q<i>` =
    /// `motor<i>` + `spring<i>`), rad.
    pub link_range: [f64; 2],
    /// Torque limit (`ctrlrange` of the motor actuator on `motor<i>`), N m.
    pub max_torque: f64,
}

/// What the controller knows and how it is tuned (the file's `<custom>`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// Control loop rate, Hz (`ctrl_rate_hz`).
    pub ctrl_rate_hz: f64,
    /// Sensor / recording rate, Hz (`sensor_rate_hz`).
    pub sensor_rate_hz: f64,
    /// PD gain on the motor angle, N m/rad (`kp_motor`).
    pub kp_motor: Joints,
    /// Damping on the motor velocity, N m s/rad (`kd_motor`).
    pub kd_motor: Joints,
    /// PD gain on the link angle, N m/rad (`kp_link`).
    pub kp_link: Joints,
    /// PD gain on the link velocity error, N m s/rad (`kd_link`).
    pub kd_link: Joints,
    /// Spring stiffness the controller assumes, N m/rad (`est_spring_stiffness`).
    pub est_spring_stiffness: Joints,
    /// Stiction feed-forward torque, N m (`est_stiction`).
    pub est_stiction: Joints,
    /// Desired speeds below this count as zero in `sign(qdot_des)`, rad/s
    /// (`stiction_deadband`).
    pub stiction_deadband: f64,
    /// Lower link-angle limits the controller enforces on the desired
    /// trajectory, rad (`q_min`).
    pub q_min: Joints,
    /// Upper link-angle limits, rad (`q_max`).
    pub q_max: Joints,
}

/// The putter head's collision box: the model file's
/// `<geom name="putter_head" type="box">`, in the frame of the link that
/// carries it.
#[derive(Clone, Debug, PartialEq)]
pub struct PutterHead {
    /// The link (0-based joint index) the head moves with.
    pub link: usize,
    /// The box's pose in that link's frame.
    pub pose: Isometry3<f64>,
    /// Half extents of the box along its own axes, m.
    pub half_extents: [f64; 3],
    /// Putter-ball sliding friction (the geom's `friction`).
    pub friction: f64,
}

/// The ball and hole of the putting task (the file's `<custom>` `ball_*`
/// and `hole_*` entries; docs/arm.md §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallParams {
    /// Ball mass, kg (`ball_mass`).
    pub mass: f64,
    /// Ball radius, m (`ball_radius`).
    pub radius: f64,
    /// Putter-ball coefficient of restitution (`ball_putter_restitution`).
    pub restitution: f64,
    /// Ball-green sliding friction (`ball_green_friction`).
    pub green_friction: f64,
    /// Hole diameter, m (`hole_diameter`).
    pub hole_diameter: f64,
    /// Capture speed of a ball over the hole's centre, m/s
    /// (`hole_capture_speed`).
    pub capture_speed: f64,
}

/// What the putting task needs from the model file.
#[derive(Clone, Debug, PartialEq)]
pub struct GolfModel {
    /// The striking face.
    pub head: PutterHead,
    /// Ball and hole.
    pub ball: BallParams,
}

/// A loaded, validated arm model.
#[derive(Clone, Debug)]
pub struct ArmModel {
    path: PathBuf,
    pub(crate) timestep: f64,
    pub(crate) gravity: [f64; 3],
    pub(crate) joints: [JointParams; NJ],
    pub(crate) link_stop_stiffness: f64,
    pub(crate) link_stop_damping: f64,
    /// The controller's parameters. Unlike the physics (fixed by the file),
    /// these may be changed in code; [`track()`](crate::track()) re-validates them.
    pub controller: ControllerParams,
    truth: GravityModel,
    estimate: GravityModel,
    golf: Option<GolfModel>,
    /// Each rotor's inertia about its axis: the `armature` plus the rotor
    /// body's own, kg m^2.
    pub(crate) rotor_inertia: Joints,
    /// The links alone (the rotors are the arm's own states, docs/arm.md §1).
    pub(crate) robot: MjcfRobot,
}

impl ArmModel {
    /// Loads the model shipped with the project ([`default_model_path`]).
    pub fn load_default() -> Result<Self, SimError> {
        Self::from_file(default_model_path())
    }

    /// Loads and validates a model file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let xml = std::fs::read_to_string(path)
            .map_err(|source| SimError::Io { path: path.to_path_buf(), source })?;
        Self::from_str_at(&xml, path)
    }

    /// Parses a model from MJCF text; `path` names it in error messages and
    /// anchors `<include>` resolution.
    pub fn from_str_at(xml: &str, path: &Path) -> Result<Self, SimError> {
        let base = path.parent().unwrap_or(Path::new("."));
        let model = Model::from_str(xml, base).map_err(|e| SimError::model(path, e.to_string()))?;
        let custom = Custom::parse(xml, path)?;
        let chain = Chain::find(&model, path)?;
        let mut joints = chain.joint_params(&model, path)?;
        for (j, r) in link_ranges(xml, path)?.into_iter().enumerate() {
            joints[j].link_range = r;
        }
        let link_stop_stiffness = custom.nonneg_scalar("link_stop_stiffness", path)?;
        let link_stop_damping = custom.nonneg_scalar("link_stop_damping", path)?;
        let controller = custom.controller(path)?;
        validate_controller(&controller, model.option.timestep, path)?;
        let truth = chain.gravity_model(&model, None, path)?;
        let est = (custom.names("est_body_names", path)?, custom.numeric("est_body_mass", None, path)?);
        let estimate = chain.gravity_model(&model, Some(est), path)?;
        let golf = golf_model(&model, &chain, &custom, path)?;
        let rotor_inertia = chain.rotor_inertia(&model, &joints);
        let opts = MjcfLoaderOptions {
            make_roots_fixed: true,
            create_colliders_from_collision_shapes: false,
            rigid_body_blueprint: rapier3d::prelude::RigidBodyBuilder::dynamic().can_sleep(false),
            ..Default::default()
        };
        let mut fused = model.clone();
        crate::fuse::fuse_static_leaves(&mut fused);
        let motors: Vec<String> = (1..=NJ).map(|j| format!("motor{j}")).collect();
        crate::fuse::fold_rotors(&mut fused, &motors);
        // `Arm` applies the link stops itself; the loader would turn the
        // fixed tendons into joint couplings.
        fused.tendons.clear();
        let robot = MjcfRobot::from_model(&fused, opts, base);
        Ok(ArmModel {
            path: path.to_path_buf(),
            timestep: model.option.timestep,
            gravity: model.option.gravity,
            joints,
            link_stop_stiffness,
            link_stop_damping,
            controller,
            truth,
            estimate,
            golf,
            rotor_inertia,
            robot,
        })
    }

    /// The putter head and the ball, if the file has them (both or neither).
    pub fn golf(&self) -> Option<&GolfModel> {
        self.golf.as_ref()
    }

    /// World pose of the putter head's box at link angles `q` (`None`: the
    /// file has no putter head).
    pub fn putter_head_pose(&self, q: &Joints) -> Option<Isometry3<f64>> {
        let head = &self.golf.as_ref()?.head;
        Some(self.truth.link_poses(q)[head.link] * head.pose)
    }

    /// The file this model was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Physics time step (`<option timestep>`), s.
    pub fn timestep(&self) -> f64 {
        self.timestep
    }

    /// Gravity vector (`<option gravity>`), m/s^2.
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity
    }

    /// Per-joint physical parameters as read from the file (read-only: the
    /// Rapier world is built from the file).
    pub fn joints(&self) -> &[JointParams; NJ] {
        &self.joints
    }

    /// Stiffness (N m/rad) and damping (N m s/rad) of the penalty link stops.
    pub fn link_stop(&self) -> (f64, f64) {
        (self.link_stop_stiffness, self.link_stop_damping)
    }

    /// Checks [`ArmModel::controller`] (which code may have changed).
    pub fn validate_controller(&self) -> Result<(), SimError> {
        validate_controller(&self.controller, self.timestep, &self.path)
            .map_err(|e| SimError::InvalidInput(e.to_string()))
    }

    /// Holding torque of the true (simulated) gravity at link angles `q`:
    /// the joint torque that keeps the arm static, N m.
    pub fn gravity_torque_true(&self, q: &Joints) -> Joints {
        self.truth.holding_torque(q, &self.gravity)
    }

    /// The controller's estimate of the holding torque at `q`, N m.
    pub fn gravity_torque_estimate(&self, q: &Joints) -> Joints {
        self.estimate.holding_torque(q, &self.gravity)
    }

    /// Moment of inertia about joint `j`'s axis (0-based) of everything
    /// distal to the spring of joint `j` (the link side), at link angles
    /// `q`, kg m^2; `None` for `j >= NJ`.
    pub fn link_inertia_about_joint(&self, j: usize, q: &Joints) -> Option<f64> {
        (j < NJ).then(|| self.truth.inertia_about_joint(j, q))
    }
}

fn validate_controller(c: &ControllerParams, dt: f64, path: &Path) -> Result<(), SimError> {
    let bad = |m: String| Err(SimError::model(path, m));
    if !(dt.is_finite() && dt > 0.0) {
        return bad(format!("<option timestep> must be positive, got {dt}"));
    }
    if !(c.ctrl_rate_hz.is_finite() && c.ctrl_rate_hz > 0.0) {
        return bad("custom numeric ctrl_rate_hz must be positive".into());
    }
    let steps = 1.0 / (c.ctrl_rate_hz * dt);
    if steps < 0.999 || (steps - steps.round()).abs() > 1e-6 {
        return bad(format!(
            "control period 1/ctrl_rate_hz must be a whole number of timesteps (got {steps})"
        ));
    }
    if !(c.sensor_rate_hz.is_finite() && c.sensor_rate_hz > 0.0) {
        return bad("custom numeric sensor_rate_hz must be positive".into());
    }
    let all = [
        c.kp_motor,
        c.kd_motor,
        c.kp_link,
        c.kd_link,
        c.est_spring_stiffness,
        c.est_stiction,
        c.q_min,
        c.q_max,
    ];
    if all.iter().flatten().chain([&c.stiction_deadband]).any(|x| !x.is_finite()) {
        return bad("controller parameters must be finite".into());
    }
    for j in 0..NJ {
        if c.kp_motor[j].is_nan() || c.kp_motor[j] <= 0.0 {
            return bad(format!("custom numeric kp_motor[{j}] must be positive"));
        }
        if c.est_spring_stiffness[j].is_nan() || c.est_spring_stiffness[j] <= 0.0 {
            return bad(format!("custom numeric est_spring_stiffness[{j}] must be positive"));
        }
        if c.q_min[j] >= c.q_max[j] {
            return bad(format!("custom numeric q_min[{j}] must be below q_max[{j}]"));
        }
    }
    Ok(())
}

/// The `<custom>` section, read with a plain XML parser (MJCF loaders skip it).
struct Custom {
    numeric: Vec<(String, Vec<f64>)>,
    text: Vec<(String, String)>,
}

impl Custom {
    fn parse(xml: &str, path: &Path) -> Result<Self, SimError> {
        let doc = roxmltree::Document::parse(xml).map_err(|e| SimError::model(path, e.to_string()))?;
        let mut out = Custom { numeric: Vec::new(), text: Vec::new() };
        let customs = doc.descendants().filter(|n| n.has_tag_name("custom"));
        for node in customs.flat_map(|c| c.children()).filter(|n| n.is_element()) {
            let name = node.attribute("name").unwrap_or("").to_string();
            let data = node.attribute("data").unwrap_or("");
            match node.tag_name().name() {
                "numeric" => out.numeric.push((name.clone(), parse_numbers(data, &name, path)?)),
                "text" => out.text.push((name, data.to_string())),
                _ => {}
            }
        }
        Ok(out)
    }

    fn numeric(&self, name: &str, len: Option<usize>, path: &Path) -> Result<Vec<f64>, SimError> {
        let Some((_, v)) = self.numeric.iter().find(|(n, _)| n == name) else {
            return Err(SimError::model(path, format!("missing <custom><numeric name=\"{name}\">")));
        };
        if let Some(len) = len
            && v.len() != len
        {
            return Err(SimError::model(
                path,
                format!("custom numeric {name} needs {len} values, has {}", v.len()),
            ));
        }
        Ok(v.clone())
    }

    fn has(&self, name: &str) -> bool {
        self.numeric.iter().any(|(n, _)| n == name)
    }

    fn joints(&self, name: &str, path: &Path) -> Result<Joints, SimError> {
        let v = self.numeric(name, Some(NJ), path)?;
        Ok([v[0], v[1], v[2], v[3]])
    }

    fn scalar(&self, name: &str, path: &Path) -> Result<f64, SimError> {
        Ok(self.numeric(name, Some(1), path)?[0])
    }

    fn nonneg_scalar(&self, name: &str, path: &Path) -> Result<f64, SimError> {
        let x = self.scalar(name, path)?;
        if x < 0.0 {
            return Err(SimError::model(path, format!("custom numeric {name} must be >= 0, got {x}")));
        }
        Ok(x)
    }

    fn names(&self, name: &str, path: &Path) -> Result<Vec<String>, SimError> {
        let Some((_, v)) = self.text.iter().find(|(n, _)| n == name) else {
            return Err(SimError::model(path, format!("missing <custom><text name=\"{name}\">")));
        };
        Ok(v.split_whitespace().map(str::to_string).collect())
    }

    fn controller(&self, path: &Path) -> Result<ControllerParams, SimError> {
        Ok(ControllerParams {
            ctrl_rate_hz: self.scalar("ctrl_rate_hz", path)?,
            sensor_rate_hz: self.scalar("sensor_rate_hz", path)?,
            kp_motor: self.joints("kp_motor", path)?,
            kd_motor: self.joints("kd_motor", path)?,
            kp_link: self.joints("kp_link", path)?,
            kd_link: self.joints("kd_link", path)?,
            est_spring_stiffness: self.joints("est_spring_stiffness", path)?,
            est_stiction: self.joints("est_stiction", path)?,
            stiction_deadband: self.scalar("stiction_deadband", path)?,
            q_min: self.joints("q_min", path)?,
            q_max: self.joints("q_max", path)?,
        })
    }
}

const BALL_KEYS: [&str; 6] = [
    "ball_mass",
    "ball_radius",
    "ball_putter_restitution",
    "ball_green_friction",
    "hole_diameter",
    "hole_capture_speed",
];

/// The putter head geom and the ball constants: both present, or neither.
fn golf_model(
    model: &Model,
    chain: &Chain,
    custom: &Custom,
    path: &Path,
) -> Result<Option<GolfModel>, SimError> {
    let head = putter_head(model, chain, path)?;
    let present: Vec<_> = BALL_KEYS.iter().filter(|k| custom.has(k)).collect();
    let (head, ball) = match (head, present.len()) {
        (None, 0) => return Ok(None),
        (Some(head), n) if n == BALL_KEYS.len() => (head, ball_params(custom, path)?),
        (Some(_), _) => {
            let missing: Vec<_> = BALL_KEYS.iter().filter(|k| !custom.has(k)).copied().collect();
            let message = format!("the putter_head geom needs <custom> numerics {}", missing.join(", "));
            return Err(SimError::model(path, message));
        }
        (None, _) => {
            let message = "the ball_* and hole_* numerics need a box geom named putter_head";
            return Err(SimError::model(path, message));
        }
    };
    Ok(Some(GolfModel { head, ball }))
}

fn ball_params(custom: &Custom, path: &Path) -> Result<BallParams, SimError> {
    let positive = |name: &str| {
        let x = custom.scalar(name, path)?;
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(SimError::model(path, format!("custom numeric {name} must be > 0, got {x}")))
        }
    };
    let restitution = custom.scalar("ball_putter_restitution", path)?;
    if !(0.0..=1.0).contains(&restitution) {
        let message = format!("custom numeric ball_putter_restitution must be in [0, 1], got {restitution}");
        return Err(SimError::model(path, message));
    }
    let ball = BallParams {
        mass: positive("ball_mass")?,
        radius: positive("ball_radius")?,
        restitution,
        green_friction: positive("ball_green_friction")?,
        hole_diameter: positive("hole_diameter")?,
        capture_speed: positive("hole_capture_speed")?,
    };
    if ball.hole_diameter <= 2.0 * ball.radius {
        let message = format!(
            "hole_diameter ({} m) must exceed the ball's diameter ({} m)",
            ball.hole_diameter,
            2.0 * ball.radius
        );
        return Err(SimError::model(path, message));
    }
    Ok(ball)
}

/// The box geom named `putter_head`, if any, in the frame of its link.
fn putter_head(model: &Model, chain: &Chain, path: &Path) -> Result<Option<PutterHead>, SimError> {
    let found = model.bodies_iter().find_map(|(id, e)| {
        e.body.geoms.iter().find(|g| g.name.as_deref() == Some("putter_head")).map(|g| (id, g))
    });
    let Some((id, geom)) = found else { return Ok(None) };
    let fail = |m: &str| Err(SimError::model(path, format!("geom putter_head: {m}")));
    if geom.type_ != mjcf_rs::body::GeomType::Box || geom.fromto.is_some() {
        return fail("must be a box given by pos and size (no fromto)");
    }
    if !geom.size.iter().all(|x| x.is_finite() && *x > 0.0) {
        return fail("size must be three half extents > 0");
    }
    if !(geom.friction[0].is_finite() && geom.friction[0] >= 0.0) {
        return fail("friction must be >= 0");
    }
    let (Some(link), pose) = chain.attachment(model, id) else {
        return fail("must be on a body that moves with a link of the arm");
    };
    Ok(Some(PutterHead {
        link,
        pose: pose * pose_from(&geom.pose),
        half_extents: geom.size,
        friction: geom.friction[0],
    }))
}

/// Ranges of the fixed tendons `q1..q4` (each `motor<i>` + `spring<i>`).
fn link_ranges(xml: &str, path: &Path) -> Result<[[f64; 2]; NJ], SimError> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| SimError::model(path, e.to_string()))?;
    let mut out = [[0.0; 2]; NJ];
    for (j, r) in out.iter_mut().enumerate() {
        let name = format!("q{}", j + 1);
        let err = |m: &str| SimError::model(path, format!("tendon {name}: {m}"));
        let node = doc
            .descendants()
            .find(|n| n.has_tag_name("fixed") && n.attribute("name") == Some(name.as_str()))
            .ok_or_else(|| err("missing <tendon><fixed> (the link-side end stops)"))?;
        let mut terms: Vec<(String, f64)> = Vec::new();
        for t in node.children().filter(|n| n.has_tag_name("joint")) {
            let coef = t.attribute("coef").unwrap_or("1").parse::<f64>().map_err(|_| err("bad coef"))?;
            terms.push((t.attribute("joint").unwrap_or("").to_string(), coef));
        }
        terms.sort_by(|a, b| a.0.cmp(&b.0));
        let want = vec![(format!("motor{}", j + 1), 1.0), (format!("spring{}", j + 1), 1.0)];
        if terms != want || node.attribute("limited") != Some("true") {
            return Err(err("must be limited=\"true\" with joints motor<i> and spring<i>, each coef 1"));
        }
        let range = parse_numbers(node.attribute("range").unwrap_or(""), &name, path)?;
        match range[..] {
            [lo, hi] if lo < hi => *r = [lo, hi],
            _ => return Err(err("range must be two numbers lo < hi")),
        }
    }
    Ok(out)
}

fn parse_numbers(data: &str, name: &str, path: &Path) -> Result<Vec<f64>, SimError> {
    data.split_whitespace()
        .map(|s| match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(SimError::model(path, format!("custom numeric {name}: `{s}` is not a finite number"))),
        })
        .collect()
}

/// The MJCF bodies of the four rotor/link pairs.
struct Chain {
    rotor: [BodyId; NJ],
    link: [BodyId; NJ],
}

impl Chain {
    fn find(model: &Model, path: &Path) -> Result<Self, SimError> {
        let mut rotor = [0; NJ];
        let mut link = [0; NJ];
        for j in 0..NJ {
            rotor[j] = body_with_joint(model, &format!("motor{}", j + 1), path)?;
            link[j] = body_with_joint(model, &format!("spring{}", j + 1), path)?;
            if model.bodies[link[j]].parent != Some(rotor[j]) {
                return Err(SimError::model(
                    path,
                    format!("the body of joint spring{0} must be the child of the body of motor{0}", j + 1),
                ));
            }
            if j > 0 && moving_ancestor(model, rotor[j]) != Some(link[j - 1]) {
                return Err(SimError::model(
                    path,
                    format!("the body of joint motor{} must hang from the body of spring{}", j + 1, j),
                ));
            }
        }
        if moving_ancestor(model, rotor[0]).is_some() {
            return Err(SimError::model(path, "the body of motor1 must be fixed to the world"));
        }
        for (id, entry) in model.bodies_iter() {
            let ours = rotor.contains(&id) || link.contains(&id);
            if !ours && !entry.body.joints.is_empty() {
                return Err(SimError::model(
                    path,
                    format!("body {:?} has a joint that is not part of the arm", entry.body.name),
                ));
            }
        }
        Ok(Chain { rotor, link })
    }

    /// Each rotor's inertia about its hinge: the armature and its body's.
    fn rotor_inertia(&self, model: &Model, joints: &[JointParams; NJ]) -> Joints {
        std::array::from_fn(|j| {
            let body = &model.bodies[self.rotor[j]].body;
            let hinge = &body.joints[0];
            let own = body
                .inertial
                .as_ref()
                .map_or(0.0, |i| crate::fuse::axis_inertia(i, hinge.pos, normalized(hinge.axis)));
            joints[j].armature + own
        })
    }

    fn joint_params(&self, model: &Model, path: &Path) -> Result<[JointParams; NJ], SimError> {
        let mut out = Vec::with_capacity(NJ);
        for j in 0..NJ {
            let m = &model.bodies[self.rotor[j]].body.joints[0];
            let s = &model.bodies[self.link[j]].body.joints[0];
            let name = |p: &str| format!("{p}{}", j + 1);
            check_coaxial(model, self.link[j], m, s, j, path)?;
            let motor_range = joint_range(m.range, &name("motor"), path)?;
            let spring_range = joint_range(s.range, &name("spring"), path)?;
            let params = JointParams {
                axis: normalized(m.axis),
                armature: nonneg(m.armature, &name("motor"), "armature", path)?,
                motor_damping: nonneg(m.damping, &name("motor"), "damping", path)?,
                motor_friction: nonneg(m.frictionloss, &name("motor"), "frictionloss", path)?,
                stiffness: positive(s.stiffness, &name("spring"), "stiffness", path)?,
                spring_damping: nonneg(s.damping, &name("spring"), "damping", path)?,
                motor_range,
                spring_range,
                link_range: [f64::NEG_INFINITY, f64::INFINITY],
                max_torque: max_torque(model, &name("motor"), path)?,
            };
            if m.stiffness != 0.0 || s.armature != 0.0 || s.frictionloss != 0.0 {
                return Err(SimError::model(
                    path,
                    format!("motor{0} must have no stiffness, spring{0} no armature or frictionloss", j + 1),
                ));
            }
            out.push(params);
        }
        Ok(out.try_into().expect("NJ joints"))
    }

    /// Kinematics and masses for gravity; `estimate` replaces the masses of
    /// the named bodies (all others are left out, as the controller knows
    /// only those).
    fn gravity_model(
        &self,
        model: &Model,
        estimate: Option<(Vec<String>, Vec<f64>)>,
        path: &Path,
    ) -> Result<GravityModel, SimError> {
        let frames = self.frames(model);
        let mut points = Vec::new();
        for (id, entry) in model.bodies_iter() {
            let Some(inertial) = &entry.body.inertial else { continue };
            if !(inertial.mass.is_finite() && inertial.mass >= 0.0) {
                let name = entry.body.name.as_deref().unwrap_or("?");
                return Err(SimError::model(path, format!("body {name}: <inertial> mass must be >= 0")));
            }
            let (link, pose) = self.attachment(model, id);
            // A moving body without mass has no dynamics (MuJoCo refuses it too).
            if link.is_some() && inertial.mass == 0.0 {
                let name = entry.body.name.as_deref().unwrap_or("?");
                let message =
                    format!("body {name}: <inertial> mass is 0, expected > 0 for a body that moves");
                return Err(SimError::model(path, message));
            }
            let frame = pose * pose_from(&inertial.pose);
            let inertia = frame.rotation.to_rotation_matrix().into_inner()
                * inertia_matrix(&inertial.inertia)
                * frame.rotation.to_rotation_matrix().into_inner().transpose();
            let com = Point3::from(frame.translation.vector);
            let name = entry.body.name.clone().unwrap_or_default();
            points.push(MassPoint { link, com, mass: inertial.mass, inertia, name });
        }
        if let Some((names, masses)) = estimate {
            if names.len() != masses.len() {
                return Err(SimError::model(path, "est_body_names and est_body_mass differ in length"));
            }
            let mut est = Vec::new();
            for (n, m) in names.iter().zip(masses) {
                let Some(p) = points.iter().find(|p| &p.name == n) else {
                    return Err(SimError::model(
                        path,
                        format!("est_body_names: no body with an <inertial> named {n}"),
                    ));
                };
                if m < 0.0 {
                    return Err(SimError::model(path, format!("est_body_mass of {n} must be >= 0")));
                }
                est.push(MassPoint { mass: m, ..p.clone() });
            }
            points = est;
        }
        Ok(GravityModel::new(frames, points))
    }

    fn frames(&self, model: &Model) -> [JointFrame; NJ] {
        std::array::from_fn(|j| {
            let rotor = &model.bodies[self.rotor[j]].body;
            let (_, base) = if j == 0 {
                (None, fixed_pose_in_world(model, self.rotor[0]))
            } else {
                (Some(j - 1), pose_in_link(model, self.rotor[j], self.link[j - 1]))
            };
            let m = &rotor.joints[0];
            JointFrame {
                offset: base,
                axis: Unit::new_normalize(vec3_arr(normalized(m.axis))),
                pivot: Point3::from(vec3_arr(m.pos)),
            }
        })
    }

    /// Which link a joint-free body moves with, and its pose in that link's
    /// frame (rotor bodies are attached to their own link: their centre of
    /// mass sits on the joint axis, so this is exact for them too).
    fn attachment(&self, model: &Model, id: BodyId) -> (Option<usize>, Isometry3<f64>) {
        let mut pose = Isometry3::identity();
        let mut cur = id;
        loop {
            if let Some(j) = self.link.iter().position(|&l| l == cur) {
                return (Some(j), pose);
            }
            if let Some(j) = self.rotor.iter().position(|&r| r == cur) {
                return (Some(j), pose);
            }
            pose = body_pose(model, cur) * pose;
            match model.bodies[cur].parent {
                Some(p) if p != 0 => cur = p,
                _ => return (None, pose),
            }
        }
    }
}

fn body_with_joint(model: &Model, name: &str, path: &Path) -> Result<BodyId, SimError> {
    for (id, entry) in model.bodies_iter() {
        let joints = &entry.body.joints;
        if joints.iter().any(|j| j.name.as_deref() == Some(name)) {
            if joints.len() != 1 || joints[0].type_ != JointType::Hinge {
                return Err(SimError::model(
                    path,
                    format!("joint {name} must be the only joint of its body, a hinge"),
                ));
            }
            return Ok(id);
        }
    }
    Err(SimError::model(path, format!("missing hinge joint named {name}")))
}

/// The nearest ancestor of `id` that has a joint, if any.
fn moving_ancestor(model: &Model, id: BodyId) -> Option<BodyId> {
    let mut cur = model.bodies[id].parent?;
    loop {
        if cur == 0 {
            return None;
        }
        if !model.bodies[cur].body.joints.is_empty() {
            return Some(cur);
        }
        cur = model.bodies[cur].parent?;
    }
}

fn check_coaxial(
    model: &Model,
    link: BodyId,
    m: &mjcf_rs::body::Joint,
    s: &mjcf_rs::body::Joint,
    j: usize,
    path: &Path,
) -> Result<(), SimError> {
    let pose = body_pose(model, link);
    let same_frame = pose.translation.vector.norm() < 1e-9 && pose.rotation.angle() < 1e-9;
    let same_axis = (vec3_arr(normalized(m.axis)) - vec3_arr(normalized(s.axis))).norm() < 1e-9;
    let same_pos = (vec3_arr(m.pos) - vec3_arr(s.pos)).norm() < 1e-9;
    if same_frame && same_axis && same_pos {
        Ok(())
    } else {
        Err(SimError::model(
            path,
            format!(
                "spring{0} must be coaxial with motor{0} (link body at the rotor body's origin, same axis and pos)",
                j + 1
            ),
        ))
    }
}

fn joint_range(range: Option<[f64; 2]>, name: &str, path: &Path) -> Result<[f64; 2], SimError> {
    match range {
        Some([a, b]) if a.is_finite() && b.is_finite() && a < b => Ok([a, b]),
        _ => Err(SimError::model(path, format!("joint {name} needs a range lo < hi"))),
    }
}

fn nonneg(x: f64, joint: &str, field: &str, path: &Path) -> Result<f64, SimError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(SimError::model(path, format!("joint {joint}: {field} must be >= 0, got {x}")))
    }
}

fn positive(x: f64, joint: &str, field: &str, path: &Path) -> Result<f64, SimError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(SimError::model(path, format!("joint {joint}: {field} must be > 0, got {x}")))
    }
}

fn max_torque(model: &Model, joint: &str, path: &Path) -> Result<f64, SimError> {
    let act = model.actuators.iter().find(|a| a.joint.as_deref() == Some(joint));
    let Some(act) = act else {
        return Err(SimError::model(path, format!("no <motor> actuator on joint {joint}")));
    };
    match act.ctrl_range {
        Some([lo, hi]) if hi > 0.0 && (lo + hi).abs() < 1e-12 => Ok(hi),
        _ => Err(SimError::model(
            path,
            format!("actuator on joint {joint} needs a symmetric ctrlrange -max max"),
        )),
    }
}

fn normalized(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if n > 0.0 { [a[0] / n, a[1] / n, a[2] / n] } else { [0.0, 0.0, 1.0] }
}

fn vec3_arr(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn vec3(v: mjcf_rs::glam::DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A body's pose in its parent's frame, as nalgebra.
fn body_pose(model: &Model, id: BodyId) -> Isometry3<f64> {
    pose_from(&model.bodies[id].body.pose)
}

fn inertia_matrix(spec: &mjcf_rs::body::InertiaSpec) -> Matrix3<f64> {
    use mjcf_rs::body::InertiaSpec;
    match spec {
        InertiaSpec::Diagonal(d) => Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2])),
        InertiaSpec::Full(f) => Matrix3::new(f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2]),
    }
}

fn pose_from(p: &mjcf_rs::Pose) -> Isometry3<f64> {
    let r = p.rotation;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z));
    Isometry3::from_parts(Translation3::from(vec3(p.translation)), q)
}

/// Pose of a body in the world when it and its ancestors have no joint
/// (its own joint is applied separately).
fn fixed_pose_in_world(model: &Model, id: BodyId) -> Isometry3<f64> {
    let mut pose = body_pose(model, id);
    let mut cur = model.bodies[id].parent;
    while let Some(p) = cur {
        if p == 0 {
            break;
        }
        pose = body_pose(model, p) * pose;
        cur = model.bodies[p].parent;
    }
    pose
}

/// Pose of rotor body `id` in the frame of link body `link` (an ancestor
/// reached through joint-free bodies only).
fn pose_in_link(model: &Model, id: BodyId, link: BodyId) -> Isometry3<f64> {
    let mut pose = body_pose(model, id);
    let mut cur = model.bodies[id].parent;
    while let Some(p) = cur {
        if p == link {
            break;
        }
        pose = body_pose(model, p) * pose;
        cur = model.bodies[p].parent;
    }
    pose
}
