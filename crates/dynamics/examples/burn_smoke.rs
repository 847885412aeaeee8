//! A minimal burn 0.22 program: device, tensors, Linear, autodiff, Adam, save/load.

use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};

/// A tiny two-layer model.
#[derive(Module, Debug)]
struct Tiny {
    a: Linear,
    b: Linear,
}

impl Tiny {
    fn new(device: &Device) -> Self {
        Self {
            a: LinearConfig::new(3, 8).init(device),
            b: LinearConfig::new(8, 1).init(device),
        }
    }
    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.b
            .forward(burn::tensor::activation::relu(self.a.forward(x)))
    }
}

fn main() {
    // Devices: plain CPU (flex) and its autodiff decorator.
    let cpu = Device::flex();
    let dev = cpu.clone().autodiff();

    // Tensor from Vec<f32> and back.
    let x = Tensor::<2>::from_data(
        TensorData::new(vec![1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0], [2, 3]),
        &dev,
    );
    let v: Vec<f32> = x.to_data().try_to_vec::<f32>().unwrap();
    println!("x = {v:?} dims {:?}", x.dims());

    // A Linear with hand-set weights (deterministic): weight is [d_in, d_out].
    let w = Param::from_tensor(Tensor::<2>::from_data(
        TensorData::new(vec![0.1f32; 3 * 8], [3, 8]),
        &dev,
    ));
    let mut model = Tiny::new(&dev);
    model.a.weight = w;

    // Forward, loss, backward, read a gradient.
    let y = model.forward(x.clone());
    let target = Tensor::<2>::zeros([2, 1], &dev);
    let loss = (y - target).powf_scalar(2.0).mean();
    let grads = loss.backward();
    let g = model.a.weight.val().grad(&grads).expect("grad");
    println!(
        "loss {:?} grad dims {:?}",
        loss.to_data().try_to_vec::<f32>().unwrap(),
        g.dims()
    );

    // One Adam step.
    let mut optim = AdamConfig::new().init();
    let gp = GradientsParams::from_grads(grads, &model);
    model = optim.step(1e-2, model, gp);
    let loss2 = (model.forward(x.clone())).powf_scalar(2.0).mean();
    println!(
        "loss after step {:?}",
        loss2.into_data().try_into_vec::<f32>().unwrap()
    );

    // Save / load through burn's record (burnpack file).
    let path = std::env::temp_dir().join("tiny.bpk");
    model.clone().save_file(&path).expect("save");
    let loaded = Tiny::new(&dev).load_file(&path);
    let same = loaded
        .forward(x.clone())
        .into_data()
        .try_into_vec::<f32>()
        .unwrap()
        == model.forward(x).into_data().try_into_vec::<f32>().unwrap();
    println!("reload identical: {same}");

    // Inference without autodiff: move the module to the plain device.
    let infer = model.valid();
    let _ = infer.forward(Tensor::<2>::ones([1, 3], &cpu));
}
