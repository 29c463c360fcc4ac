# Host build with the system toolchain: no packages, no network.
from SCons.Script import DefaultEnvironment, Default

env = DefaultEnvironment()
Default(env.BuildProgram())
