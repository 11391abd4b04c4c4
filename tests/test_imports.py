"""Import and rendering hygiene: what mjsat loads beside an RL library.

torch's optimizers import triton, whose bundled LLVM crashes the process
(signal 11) when Mesa's EGL has already loaded the system LLVM; dm_control
with MUJOCO_GL=egl loads it at import.  So the Gymnasium environments must
never set MUJOCO_GL, nor import dm_control or an OpenGL library, unless a
MuJoCo frame is rendered.  Each check runs in a fresh interpreter without
MUJOCO_GL and without a display (the test process itself has imported
dm_control by now).
"""

from __future__ import annotations

import json
import sys

import pytest

from mjsat.registration import GYM_IDS, SCALED_GYM_IDS
from tests.support import run_headless

#: File names of the OpenGL stack's shared objects (GLVND's libEGL, libGL,
#: libGLX, libGLdispatch, libOpenGL; Mesa's drivers and its LLVM; GBM;
#: OSMesa): none may be mapped into a process that rendered nothing.  (GLFW's
#: libglfw, which MuJoCo's import maps, is not one: it loads GL only when a
#: window or context is made.)
GL_LIBRARIES = (
    r"^(libEGL|libGL|libGLX|libGLdispatch|libGLESv\d|libOpenGL|libOSMesa|libLLVM|libgbm)[._-]|mesa"
)
#: Modules that only rendering may import.
RENDER_MODULES = ("dm_control", "OpenGL")

_REPORT = """
import json, os, re, sys
maps = open("/proc/self/maps").read().split("\\n")
paths = sorted({line.split()[-1] for line in maps if "/" in line})
print(json.dumps({
    "MUJOCO_GL": os.environ.get("MUJOCO_GL"),
    "modules": sorted({m.split(".")[0] for m in sys.modules}),
    "libraries": [p for p in paths if re.search(PATTERN, os.path.basename(p))],
}))
""".replace("PATTERN", repr(GL_LIBRARIES))


def fresh(code: str) -> dict:
    """Run ``code`` then the report in a new interpreter without MUJOCO_GL
    or DISPLAY; returns the report (MUJOCO_GL, top-level modules, GL
    libraries mapped)."""
    result = run_headless(code + _REPORT)
    assert result.returncode == 0, result.stderr[-2000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


_FE_ENVS = f"""
import gymnasium, numpy as np, mjsat
for env_id in {sorted([*GYM_IDS.values(), *SCALED_GYM_IDS.values()])!r}:
    env = gymnasium.make(env_id, backend="fe")
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    envs = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                              backend="fe", autoreset_mode="same_step")
    envs.reset(seed=0)
    envs.step(envs.action_space.sample())
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_fe_envs_load_no_dm_control_mujoco_or_opengl():
    """Making and stepping every FE env (single and vector): MUJOCO_GL stays
    unset, neither dm_control, PyOpenGL nor even MuJoCo is imported, and no
    library of the OpenGL stack (Mesa, its LLVM, EGL, GL) is mapped."""
    report = fresh(_FE_ENVS)
    assert report["MUJOCO_GL"] is None
    assert {"mjsat", "gymnasium"} <= set(report["modules"])
    assert not set(report["modules"]) & {*RENDER_MODULES, "mujoco", "glfw"}
    assert report["libraries"] == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_mujoco_env_without_rendering_loads_no_dm_control_or_opengl():
    """A MuJoCo env made and stepped without rendering imports MuJoCo but
    not dm_control or PyOpenGL, and maps no Mesa, LLVM, EGL or GL library
    (MuJoCo's own import may map GLFW's, which loads none of them)."""
    report = fresh(
        "import gymnasium, mjsat\n"
        "env = gymnasium.make('mjsat/FlexSat-Slew-v0', backend='mujoco')\n"
        "env.reset(seed=0)\n"
        "env.step(env.action_space.sample())\n"
    )
    assert report["MUJOCO_GL"] is None
    assert "mujoco" in report["modules"]
    assert not set(report["modules"]) & set(RENDER_MODULES)
    assert report["libraries"] == []


def test_import_mjsat_suite_sets_no_mujoco_gl():
    """``import mjsat.suite`` (the dm_control suite's package) no longer
    chooses a GL backend for the user, nor imports dm_control."""
    report = fresh("import mjsat.suite\n")
    assert report["MUJOCO_GL"] is None
    assert not set(report["modules"]) & {*RENDER_MODULES, "mujoco"}


def test_render_without_a_gl_backend_names_the_variable():
    """A MuJoCo frame with rendering disabled (MUJOCO_GL=disable: no backend
    works) raises an mjsat error that says what to set."""
    code = (
        "import os; os.environ['MUJOCO_GL'] = 'disable'\n"
        "import gymnasium, mjsat\n"
        "from mjsat.errors import SimulationError\n"
        "env = gymnasium.make('mjsat/FlexSat-Slew-v0', backend='mujoco', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "try:\n"
        "    env.render()\n"
        "except SimulationError as error:\n"
        "    print('MESSAGE', error)\n"
    )
    result = run_headless(code)
    assert result.returncode == 0, result.stderr[-2000:]
    message = [line for line in result.stdout.splitlines() if line.startswith("MESSAGE")]
    assert message, result.stdout
    assert "MUJOCO_GL=egl" in message[0] and "MUJOCO_GL=osmesa" in message[0]
    assert "MUJOCO_GL=disable" in message[0]  # what it was


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_the_check_sees_mesa_once_dm_control_loads_egl():
    """The precondition of the crash, made on purpose: dm_control imported
    with MUJOCO_GL=egl maps EGL (and, with Mesa, its LLVM), and the report
    above sees it, so the checks above can fail."""
    import ctypes.util

    if not ctypes.util.find_library("EGL"):
        pytest.skip("no libEGL on this machine")
    report = fresh("import os; os.environ['MUJOCO_GL'] = 'egl'\nimport dm_control.mujoco\n")
    assert any("libEGL" in path for path in report["libraries"])
