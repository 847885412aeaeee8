//! CPU 3D Gaussian splatting: cloud types, camera, rasterizer forward/backward, PLY I/O, mesh raster.
