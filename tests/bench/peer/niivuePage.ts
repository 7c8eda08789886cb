/**
 * The peer benchmark's NiiVue page (bundled by esbuild into niivue.js): one canvas filling the
 * window, NiiVue 0.69 in render view, and `window.peer` — load, time still frames, time a new
 * 4D frame per draw — measured as Atrium's probe measures (draw, then read one pixel back, which
 * waits for the frame).
 */
import { Niivue } from '@niivue/niivue';

type ColorMap = { R: number[]; G: number[]; B: number[]; A: number[]; I: number[] };

const canvas = document.getElementById('gl') as HTMLCanvasElement;
const nv = new Niivue({
  backColor: [0, 0, 0, 1],
  show3Dcrosshair: false,
  isColorbar: false,
  isOrientCube: false,
  loadingText: '',
  dragAndDropEnabled: false,
  logLevel: 'error',
  forceDevicePixelRatio: 1,
  isAntiAlias: false,
});
const px = new Uint8Array(4);
const gl = () => (nv as unknown as { gl: WebGL2RenderingContext }).gl;
const draw = () => {
  nv.drawScene();
  gl().readPixels(0, 0, 1, 1, gl().RGBA, gl().UNSIGNED_BYTE, px);
};
const times = { loadedMs: 0, firstFrameMs: 0 };

const peer = {
  times,
  async load(url: string, cmap: ColorMap, illumination: number) {
    await nv.attachToCanvas(canvas, false);
    nv.addColormap('atrium', cmap);
    nv.setSliceType(nv.sliceTypeRender);
    await nv.loadVolumes([{ url, colormap: 'atrium', cal_min: 0, cal_max: 255 }]);
    times.loadedMs = performance.now(); // every frame in memory, the shown one on the GPU
    nv.setRenderAzimuthElevation(180, 0); // anterior, as Atrium's bench view
    await nv.setVolumeRenderIllumination(illumination);
    draw();
    times.firstFrameMs = performance.now();
    return { frames: nv.volumes[0]!.nFrame4D ?? 1, canvas: [canvas.width, canvas.height] };
  },
  async shade(illumination: number) {
    await nv.setVolumeRenderIllumination(illumination);
    draw();
  },
  /** The whole frame, RGBA, bottom row first (as Atrium's snapshot). */
  pixels(): number[] {
    draw();
    const c = canvas;
    const out = new Uint8Array(c.width * c.height * 4);
    gl().readPixels(0, 0, c.width, c.height, gl().RGBA, gl().UNSIGNED_BYTE, out);
    return Array.from(out);
  },
  still(n: number): number[] {
    const out: number[] = [];
    for (let i = 0; i < n; i++) {
      const t0 = performance.now();
      draw();
      out.push(performance.now() - t0);
    }
    return out;
  },
  /** A new frame every draw (setFrame4D re-uploads it), as Atrium's 'dynamic' timing. */
  fourD(n: number): number[] {
    const v = nv.volumes[0]!;
    const frames = v.nFrame4D ?? 1;
    const out: number[] = [];
    for (let i = 0; i < n; i++) {
      const t0 = performance.now();
      nv.setFrame4D(v.id, ((v.frame4D ?? 0) + 7) % frames);
      draw();
      out.push(performance.now() - t0);
    }
    return out;
  },
};
(window as unknown as { peer: typeof peer }).peer = peer;
