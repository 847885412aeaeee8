//! A module's float parameters as named plain arrays (export) and back (import), keyed by the
//! module path (`motion_blocks.0.qkv.weight`). The checkpoint and the plain-Rust inference
//! both use this.

use std::collections::BTreeMap;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Tensor, TensorData};

/// One named parameter: shape and row-major values.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedTensor {
    /// Shape.
    pub shape: Vec<usize>,
    /// Row-major values.
    pub values: Vec<f32>,
}

/// All float parameters of a module by path (sorted).
pub type NamedTensors = BTreeMap<String, NamedTensor>;

#[derive(Default)]
struct Collector {
    path: Vec<String>,
    out: NamedTensors,
    failed: Vec<String>,
}

impl ModuleVisitor for Collector {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let name = self.path.join(".");
        let t = param.val();
        let shape = t.dims().to_vec();
        match t.into_data().convert::<f32>().try_into_vec::<f32>() {
            Ok(values) => {
                self.out.insert(name, NamedTensor { shape, values });
            }
            Err(e) => self.failed.push(format!("{name}: {e:?}")),
        }
    }
}

/// The float parameters of `module` by path. Errors name tensors that could not be read.
pub fn export<M: Module>(module: &M) -> Result<NamedTensors, String> {
    let mut c = Collector::default();
    module.visit(&mut c);
    if !c.failed.is_empty() {
        return Err(format!("could not read {}", c.failed.join(", ")));
    }
    Ok(c.out)
}

/// Names and shapes of `module`'s float parameters (no values).
pub fn layout<M: Module>(module: &M) -> Vec<(String, Vec<usize>)> {
    struct Shapes {
        path: Vec<String>,
        out: Vec<(String, Vec<usize>)>,
    }
    impl ModuleVisitor for Shapes {
        fn enter_module(&mut self, name: &str, _container_type: &str) {
            self.path.push(name.to_string());
        }
        fn exit_module(&mut self, _name: &str, _container_type: &str) {
            self.path.pop();
        }
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            let shape = param.lazy_shape().to_vec();
            self.out.push((self.path.join("."), shape));
        }
    }
    let mut s = Shapes {
        path: Vec::new(),
        out: Vec::new(),
    };
    module.visit(&mut s);
    s.out.sort();
    s.out
}

struct Loader<'a> {
    path: Vec<String>,
    tensors: &'a NamedTensors,
    used: Vec<String>,
    missing: Vec<String>,
    mismatched: Vec<String>,
}

impl ModuleMapper for Loader<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let name = self.path.join(".");
        let Some(t) = self.tensors.get(&name) else {
            self.missing.push(name);
            return param;
        };
        let want = param.lazy_shape().to_vec();
        if t.shape != want || t.values.len() != want.iter().product::<usize>() {
            self.mismatched.push(format!(
                "{name}: file has {:?}, model has {want:?}",
                t.shape
            ));
            return param;
        }
        self.used.push(name);
        let device = param.lazy_device();
        let id = param.id;
        let tensor = Tensor::<D>::from_data(TensorData::new(t.values.clone(), want), &device);
        param.transform_for_load(tensor, id)
    }
}

/// `module` with its float parameters replaced by `tensors` (same paths and shapes). Errors
/// list the missing, mismatched and unexpected tensors.
pub fn import<M: Module>(module: M, tensors: &NamedTensors) -> Result<M, String> {
    let mut l = Loader {
        path: Vec::new(),
        tensors,
        used: Vec::new(),
        missing: Vec::new(),
        mismatched: Vec::new(),
    };
    let module = module.map(&mut l);
    let mut problems = Vec::new();
    if !l.missing.is_empty() {
        problems.push(format!("missing tensor(s) {}", l.missing.join(", ")));
    }
    if !l.mismatched.is_empty() {
        problems.push(format!("shape mismatch: {}", l.mismatched.join("; ")));
    }
    let unused: Vec<&str> = tensors
        .keys()
        .filter(|k| !l.used.contains(k))
        .map(String::as_str)
        .filter(|k| !l.mismatched.iter().any(|m| m.starts_with(&format!("{k}:"))))
        .collect();
    if !unused.is_empty() {
        problems.push(format!("unexpected tensor(s) {}", unused.join(", ")));
    }
    if problems.is_empty() {
        Ok(module)
    } else {
        Err(problems.join("; "))
    }
}
