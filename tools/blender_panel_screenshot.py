"""The docs' picture of the add-on's panel (docs/figures/blender_panel.png), taken in a real Blender UI.

Blender as a Python module (bpy) draws no UI, so this runs in a Blender with one, headless under Xvfb:

    make blender-addon
    xvfb-run -a -s "-screen 0 1500x850x24" blender --factory-startup --python tools/blender_panel_screenshot.py \\
        -- dist/reslgan_blender.zip IN.bvh docs/figures/blender_panel.png

It installs and enables the zip, imports IN.bvh with Blender's importer, stylizes it into old with the add-on's
operator, opens the 3D view's sidebar on the reslgan tab (a click with xdotool: Blender before 4.2 has no API
for the sidebar's tab), shows frame 120 from the side and saves the 3D view (``screen.screenshot_area``).
Made with Debian's Blender 3.4.1 (whose BVH importer opens files in the removed 'rU' mode: patched here).
"""

import builtins
import os
import subprocess
import sys

import bpy

_open = builtins.open
builtins.open = lambda f, mode="r", *a, **k: _open(f, mode.replace("U", ""), *a, **k)  # the importer's 'rU'

zip_path, bvh_path, out_png = (os.path.abspath(p) for p in sys.argv[sys.argv.index("--") + 1 :])
TAB_FROM_TOP = 160  # the reslgan tab, the fourth in the sidebar's strip (Item, Tool, View, reslgan), in pixels

bpy.context.preferences.view.show_splash = False
bpy.ops.preferences.addon_install(filepath=zip_path)
bpy.ops.preferences.addon_enable(module="reslgan_blender")
for obj in list(bpy.data.objects):
    bpy.data.objects.remove(obj)
bpy.ops.import_anim.bvh(filepath=bvh_path, update_scene_fps=True, update_scene_duration=True)
bpy.ops.reslgan.stylize(style="old")
bpy.context.scene.reslgan.style = "old"
bpy.context.scene.frame_set(120)


def _view_3d():
    window = bpy.context.window_manager.windows[0]
    return window, next(a for a in window.screen.areas if a.type == "VIEW_3D")


def show_sidebar():
    window, area = _view_3d()
    area.spaces[0].show_region_ui = True
    region = next(r for r in area.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.view3d.view_axis(type="RIGHT")
        bpy.ops.view3d.view_selected()
        bpy.ops.view3d.zoom(delta=-1)


def open_tab():
    window, area = _view_3d()
    sidebar = next(r for r in area.regions if r.type == "UI")
    x, y = sidebar.x + sidebar.width - 10, window.height - (sidebar.y + sidebar.height) + TAB_FROM_TOP
    subprocess.run(["xdotool", "mousemove", str(x), str(y), "click", "1"], check=True)


def save():
    window, area = _view_3d()
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot_area(filepath=out_png)
    bpy.ops.wm.quit_blender()


bpy.app.timers.register(show_sidebar, first_interval=1.0)
bpy.app.timers.register(open_tab, first_interval=2.5)
bpy.app.timers.register(save, first_interval=5.0)
