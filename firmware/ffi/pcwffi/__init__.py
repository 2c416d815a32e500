"""pcwffi: the firmware's ctypes bindings, for the host tools and the tests.

- ``pcwffi.core``: the C control core (build/host/libpcw_core.so, firmware/ffi/pcw_ffi.h): the
  firmware's float32 kinematics, dynamics, allocation, planner and controller, one call each;
- ``pcwffi.sil``: the parameter table of the firmware built as a library (build/host/libpcw_sil.so:
  the core's parameters, then the application's app_*), names and units by index.

A package of its own so that pcwtool (alloc, model, parameter names) loads the firmware without
importing the simulator (pcwsim), which drives libpcw_sil.so for the SIL on its own.
"""
