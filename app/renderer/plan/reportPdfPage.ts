/**
 * The plan report's PDF made in the page (Send Plan to PACS…; no print dialog, no headless
 * browser): the report's SVG figures (reportText.ts `reportFigures`) rasterised here — SVG as
 * an image, drawn on a canvas at twice its size, read back as PNG — and the fonts fetched from
 * this build's own origin (vite emits DejaVu Sans from the `dejavu-fonts-ttf` package as
 * assets; the CSP's connect-src 'self' allows it), then laid out by the portable
 * app/shared/plan/reportPdf.ts, which Node tests call the same way.
 */
import regularUrl from 'dejavu-fonts-ttf/ttf/DejaVuSans.ttf?url';
import boldUrl from 'dejavu-fonts-ttf/ttf/DejaVuSans-Bold.ttf?url';
import { reportPdf } from '../../shared/plan/reportPdf.ts';
import { reportFigures, type ReportInput } from '../../shared/plan/reportText.ts';

/** An SVG document as PNG bytes, `scale` device pixels per CSS pixel. */
export async function svgToPng(svg: string, scale = 2): Promise<Uint8Array> {
  const url = URL.createObjectURL(new Blob([svg], { type: 'image/svg+xml' }));
  try {
    const img = new Image();
    img.src = url;
    await img.decode();
    const canvas = document.createElement('canvas');
    canvas.width = Math.max(1, Math.round(img.naturalWidth * scale));
    canvas.height = Math.max(1, Math.round(img.naturalHeight * scale));
    const g = canvas.getContext('2d');
    if (!g) throw new Error('no 2D canvas to draw the report’s figures on');
    g.fillStyle = '#fff'; // the report's figures sit on white, as in the HTML report
    g.fillRect(0, 0, canvas.width, canvas.height);
    g.drawImage(img, 0, 0, canvas.width, canvas.height);
    const blob = await new Promise<Blob | null>((ok) => canvas.toBlob(ok, 'image/png'));
    if (!blob) throw new Error('the report’s figure could not be encoded as PNG');
    return new Uint8Array(await blob.arrayBuffer());
  } finally {
    URL.revokeObjectURL(url);
  }
}

let fonts: Promise<{ regular: Uint8Array; bold: Uint8Array }> | null = null;
/** The report's fonts, fetched once per page (a failed fetch is tried again next time). */
function reportFonts() {
  const get = async (url: string) => {
    const r = await fetch(url);
    if (!r.ok) throw new Error(`the report's font ${url} could not be loaded (${r.status})`);
    return new Uint8Array(await r.arrayBuffer());
  };
  fonts ??= Promise.all([get(regularUrl), get(boldUrl)]).then(
    ([regular, bold]) => ({ regular, bold }),
    (e: unknown) => {
      fonts = null;
      throw e;
    },
  );
  return fonts;
}

/** The report's PDF, and what it could not show (reportPdf.ts). */
export async function reportPdfInPage(
  r: ReportInput,
): Promise<{ bytes: Uint8Array; warnings: string[] }> {
  const svg = reportFigures(r);
  const [f, cycle, rims] = await Promise.all([
    reportFonts(),
    svgToPng(svg.cycle),
    Promise.all(svg.rims.map(async (x) => ({ phase: x.phase, image: await svgToPng(x.svg) }))),
  ]);
  return reportPdf(r, { fonts: f, figures: { cycle, rims } });
}
