/**
 * The IPC handlers' tests' caller and refusals: the application window's top frame (what
 * app/main/ipc.ts `checkSender` lets through), and a rejected handler's message — what the page
 * gets of Electron's invoke — with a test failure where the call was not refused.
 */
import type { IpcCaller } from '../../app/main/ipc.ts';

export const APP_CALLER: IpcCaller = {
  senderFrame: { url: 'atrium://app/index.html', parent: null },
};

/** A rejected handler's message (the page's side of Electron's invoke: the error's message). */
export const refusal = (p: Promise<unknown>) =>
  p.then(
    () => {
      throw new Error('it was not refused');
    },
    (e: Error) => e.message,
  );
