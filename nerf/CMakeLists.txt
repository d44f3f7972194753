# The NeRF libraries, one per folder, each depending only on those above it in this list, in the
# order a training step runs: rays -> samples -> field -> composite -> loss -> Adam.
#   core       Jet evaluation, scalar kernels, random numbers, checkpoints, step stats, image error
#   optim      Adam and its learning-rate decay
#   encodings  positional encoding, spherical harmonics, the multiresolution hash grid
#   networks   dense layers and their kernels, the MLPs
#   cameras    rays and NDC, scene setup (normalisation, spaces), ray batches, camera paths,
#              camera refinement
#   rendering  stratified and pdf sampling, scene contraction, occupancy grid and ray marching,
#              volume rendering, the distortion loss
#   models     the interface the command line trains (models/model.h), then the two models:
#              models/seed (the paper's NeRF) and models/fast (hash grid + occupancy grid)
add_subdirectory(core)
add_subdirectory(optim)
add_subdirectory(encodings)
add_subdirectory(networks)
add_subdirectory(cameras)
add_subdirectory(rendering)
add_subdirectory(models)
