"""Save the largest top-level window of an X display (Xvfb) as a PNG, with the standard library
only (ctypes over libX11, zlib): what the README's picture of the whole ParaView window is made
with (Examples/gui_window_screenshot.sh). No window manager runs under Xvfb, so the window has
no frame; the picture is the screen's contents in the window's rectangle.

    python3 Examples/x11_grab.py --out FILE.png [--display :99]

Exits 1 with a message naming the display when it cannot be opened or holds no mapped window.
"""
import argparse
import ctypes
import ctypes.util
import os
import struct
import sys
import zlib


class XWindowAttributes(ctypes.Structure):
    _fields_ = [("x", ctypes.c_int), ("y", ctypes.c_int), ("width", ctypes.c_int),
                ("height", ctypes.c_int), ("border_width", ctypes.c_int), ("depth", ctypes.c_int),
                ("visual", ctypes.c_void_p), ("root", ctypes.c_ulong), ("c_class", ctypes.c_int),
                ("bit_gravity", ctypes.c_int), ("win_gravity", ctypes.c_int),
                ("backing_store", ctypes.c_int), ("backing_planes", ctypes.c_ulong),
                ("backing_pixel", ctypes.c_ulong), ("save_under", ctypes.c_int),
                ("colormap", ctypes.c_ulong), ("map_installed", ctypes.c_int),
                ("map_state", ctypes.c_int), ("all_event_masks", ctypes.c_long),
                ("your_event_mask", ctypes.c_long), ("do_not_propagate_mask", ctypes.c_long),
                ("override_redirect", ctypes.c_int), ("screen", ctypes.c_void_p)]


class XImage(ctypes.Structure):
    # the leading fields of Xlib's XImage (the function table that follows is not needed)
    _fields_ = [("width", ctypes.c_int), ("height", ctypes.c_int), ("xoffset", ctypes.c_int),
                ("format", ctypes.c_int), ("data", ctypes.POINTER(ctypes.c_ubyte)),
                ("byte_order", ctypes.c_int), ("bitmap_unit", ctypes.c_int),
                ("bitmap_bit_order", ctypes.c_int), ("bitmap_pad", ctypes.c_int),
                ("depth", ctypes.c_int), ("bytes_per_line", ctypes.c_int),
                ("bits_per_pixel", ctypes.c_int), ("red_mask", ctypes.c_ulong),
                ("green_mask", ctypes.c_ulong), ("blue_mask", ctypes.c_ulong)]


IS_VIEWABLE = 2
Z_PIXMAP = 2
ALL_PLANES = 0xFFFFFFFF


def write_png(path, width, height, rgb):
    raw = b"".join(b"\x00" + rgb[y * width * 3:(y + 1) * width * 3] for y in range(height))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--display", default=os.environ.get("DISPLAY", ""))
    args = ap.parse_args()

    x11 = ctypes.cdll.LoadLibrary(ctypes.util.find_library("X11") or "libX11.so.6")
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XDefaultRootWindow.restype = ctypes.c_ulong
    x11.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
    x11.XQueryTree.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.POINTER(ctypes.c_ulong),
                               ctypes.POINTER(ctypes.c_ulong),
                               ctypes.POINTER(ctypes.POINTER(ctypes.c_ulong)),
                               ctypes.POINTER(ctypes.c_uint)]
    x11.XGetWindowAttributes.argtypes = [ctypes.c_void_p, ctypes.c_ulong,
                                         ctypes.POINTER(XWindowAttributes)]
    x11.XGetImage.restype = ctypes.POINTER(XImage)
    x11.XGetImage.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_int, ctypes.c_int,
                              ctypes.c_uint, ctypes.c_uint, ctypes.c_ulong, ctypes.c_int]
    x11.XFree.argtypes = [ctypes.c_void_p]
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]

    dpy = x11.XOpenDisplay(args.display.encode() if args.display else None)
    if not dpy:
        sys.exit("x11_grab.py: cannot open display %r" % args.display)
    root = x11.XDefaultRootWindow(dpy)
    root_ret, parent_ret = ctypes.c_ulong(), ctypes.c_ulong()
    children, count = ctypes.POINTER(ctypes.c_ulong)(), ctypes.c_uint()
    x11.XQueryTree(dpy, root, ctypes.byref(root_ret), ctypes.byref(parent_ret),
                   ctypes.byref(children), ctypes.byref(count))
    best = None
    for i in range(count.value):
        a = XWindowAttributes()
        if x11.XGetWindowAttributes(dpy, children[i], ctypes.byref(a)) and a.map_state == IS_VIEWABLE:
            if best is None or a.width * a.height > best[2] * best[3]:
                best = (a.x, a.y, a.width, a.height)
    if children:
        x11.XFree(children)
    if best is None:
        sys.exit("x11_grab.py: display %r has no mapped top-level window" % args.display)
    ra = XWindowAttributes()
    x11.XGetWindowAttributes(dpy, root, ctypes.byref(ra))
    x0, y0 = max(best[0], 0), max(best[1], 0)
    w, h = min(best[2], ra.width - x0), min(best[3], ra.height - y0)
    img = x11.XGetImage(dpy, root, x0, y0, w, h, ALL_PLANES, Z_PIXMAP)
    if not img:
        sys.exit("x11_grab.py: XGetImage failed on display %r" % args.display)
    im = img.contents
    if im.bits_per_pixel != 32 or im.red_mask != 0xFF0000 or im.blue_mask != 0xFF:
        sys.exit("x11_grab.py: unsupported screen format (%d bits per pixel, masks %x %x %x): run "
                 "Xvfb with -screen 0 WxHx24" % (im.bits_per_pixel, im.red_mask, im.green_mask,
                                                   im.blue_mask))
    stride = im.bytes_per_line
    data = ctypes.string_at(im.data, stride * h)
    rgb = bytearray(w * h * 3)
    for y in range(h):
        row = data[y * stride:y * stride + 4 * w]  # B, G, R, X (little-endian 0x00RRGGBB)
        line = bytearray(3 * w)
        line[0::3], line[1::3], line[2::3] = row[2::4], row[1::4], row[0::4]
        rgb[y * w * 3:(y + 1) * w * 3] = line
    x11.XFree(img)  # the structure (its pixels are freed with the process, which ends here)
    x11.XCloseDisplay(dpy)
    write_png(args.out, w, h, bytes(rgb))
    print("x11_grab.py: wrote %s (%d x %d, the window at %d, %d)" % (args.out, w, h, x0, y0))


if __name__ == "__main__":
    main()
