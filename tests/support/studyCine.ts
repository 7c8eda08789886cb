/** The tests' study cine is the product's (preprocess/studyCine.ts, `npm run pacs:demo`). */
export * from '../../preprocess/studyCine.ts';
