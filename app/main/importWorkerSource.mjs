// Runs importWorker.ts from source (vitest, `npm start` before a build): TypeScript through tsx's
// loader, registered in this thread. The bundled app starts dist/importWorker.js instead.
import { register } from 'tsx/esm/api';

register();
await import('./importWorker.ts');
