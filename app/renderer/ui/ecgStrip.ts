/** ECG strip of the study's trace with the current phase marked (a canvas with a text alternative). */
export interface EcgStrip {
  root: HTMLCanvasElement;
  setPhase(cycleTime: number): void;
}

export function createEcgStrip(samplesMv: readonly number[] | undefined): EcgStrip {
  const canvas = document.createElement('canvas');
  canvas.width = 220;
  canvas.height = 60;
  canvas.setAttribute('role', 'img');
  canvas.setAttribute('aria-label', 'ECG with the current phase');
  const ctx = canvas.getContext('2d')!;
  const draw = (t: number) => {
    ctx.fillStyle = '#0e1114';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (samplesMv && samplesMv.length > 1) {
      const lo = Math.min(...samplesMv),
        hi = Math.max(...samplesMv);
      ctx.strokeStyle = '#5fd38d';
      ctx.beginPath();
      samplesMv.forEach((v, i) => {
        const x = (i / (samplesMv.length - 1)) * canvas.width;
        const y = canvas.height - 6 - ((v - lo) / (hi - lo || 1)) * (canvas.height - 12);
        if (i === 0) ctx.moveTo(x, y);
        else ctx.lineTo(x, y);
      });
      ctx.stroke();
    }
    ctx.strokeStyle = '#f5c542';
    ctx.beginPath();
    ctx.moveTo(t * canvas.width, 0);
    ctx.lineTo(t * canvas.width, canvas.height);
    ctx.stroke();
    canvas.setAttribute(
      'aria-label',
      `ECG with the current phase at ${Math.round(t * 100)} % of the R-R interval`,
    );
  };
  draw(0);
  return { root: canvas, setPhase: draw };
}
