# PlatformIO pre-script of [env:sim_lib]: link the program as a shared library, libsim.so.
Import("env")  # noqa: F821 (SCons)

env.Append(LINKFLAGS=["-shared"])  # noqa: F821
env.Replace(PROGNAME="libsim", PROGSUFFIX=".so")  # noqa: F821
