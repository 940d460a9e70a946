// Host/device qualifiers, defined once (CONVENTIONS.md habit 1). Every function a ray calls is
// marked HV_HOST_DEVICE and lives in a header under kernels/.
#pragma once

#if defined(__CUDACC__)
#define HV_HOST_DEVICE __host__ __device__
#define HV_DEVICE __device__
#define HV_FORCEINLINE __forceinline__
#else
#define HV_HOST_DEVICE
#define HV_DEVICE
#define HV_FORCEINLINE inline __attribute__((always_inline))
#endif

#if defined(__CUDA_ARCH__)
#define HV_IS_DEVICE_CODE 1
#else
#define HV_IS_DEVICE_CODE 0
#endif
