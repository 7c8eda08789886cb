/**
 * The import benchmark's plot: TRE against seconds per phase for each rigid setting, itk-wasm and
 * (where it ran) native elastix. Its own module so the SVG can be redrawn from import.json:
 *   npx tsx -e "…importPlot(json.registration, json.native.registration, json.native.threads)"
 */
import { linePlot } from './benchSupport.ts';

interface Row {
  setting: string;
  meanTreMm: number;
  secondsPerPhase: number;
}

export function importPlot(wasm: readonly Row[], native: readonly Row[], threads: number): string {
  const points = (rows: readonly Row[], labelled: boolean) =>
    [...rows]
      .sort((a, b) => a.secondsPerPhase - b.secondsPerPhase)
      .map((r) => ({
        x: r.secondsPerPhase,
        y: r.meanTreMm,
        ...(labelled ? { label: r.setting } : {}),
      }));
  return linePlot(
    'Rigid US → MR: accuracy versus time (phantom)',
    's per phase (log)',
    'TRE mean (mm)',
    [
      { name: 'itk-wasm (WebAssembly)', color: '#2471a3', points: points(wasm, true) },
      ...(native.length
        ? [{ name: `native, ${threads} threads`, color: '#c0392b', points: points(native, false) }]
        : []),
    ],
    { logX: true, scatter: true, xTicks: [0.3, 0.5, 1, 2, 3, 5, 10, 20] },
  );
}
