/** Where the Electron binary is, or why it is not there (it cannot be downloaded on every machine). */
import { createRequire } from 'node:module';
import { existsSync } from 'node:fs';

export function electronBinary(): { path: string } | { missing: string } {
  try {
    const path = createRequire(import.meta.url)('electron') as unknown as string;
    if (typeof path === 'string' && existsSync(path)) return { path };
    return { missing: `the electron package points at ${String(path)}, which does not exist` };
  } catch (e) {
    return {
      missing: `the Electron binary is not installed (${(e as Error).message.split('\n')[0]}); its download is blocked here, and npm skips electron's install script (allowScripts)`,
    };
  }
}
