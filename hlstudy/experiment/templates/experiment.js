/* The rating experiment written by `hlstudy experiment build`: consent, instructions,
 * familiarisation trials, every character once in this participant's own order with a
 * slider from "original font" to "human writing", then the questionnaire.  With the task
 * "forced-choice" every drawing (robot and human) once instead, "human or robot?" with two
 * buttons and an optional confidence slider.  Everything study-specific (texts, characters,
 * items) is in config.js; the data are jsPsych's CSV, read by `hlstudy cohort add` without a
 * map file. */
(function () {
  "use strict";

  var C = window.HLSTUDY_EXPERIMENT;
  var query = new URLSearchParams(window.location.search);

  /* The per-participant order: hlstudy/experiment/order.py, step for step (32-bit
   * FNV-1a of the id's UTF-8 bytes, mulberry32, Fisher-Yates from the end). */
  function participantSeed(text) {
    var h = 0x811c9dc5;
    var bytes = new TextEncoder().encode(text);
    for (var i = 0; i < bytes.length; i++) {
      h = Math.imul(h ^ bytes[i], 0x01000193) >>> 0;
    }
    return h >>> 0;
  }

  function mulberry32(seed) {
    var state = seed >>> 0;
    return function () {
      state = (state + 0x6d2b79f5) >>> 0;
      var t = state;
      t = Math.imul(t ^ (t >>> 15), t | 1);
      t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
      return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
    };
  }

  function trialOrder(participant, characters) {
    var order = characters.slice();
    var draw = mulberry32(participantSeed(participant));
    for (var i = order.length - 1; i > 0; i--) {
      var j = Math.floor(draw() * (i + 1));
      var kept = order[i];
      order[i] = order[j];
      order[j] = kept;
    }
    return order;
  }

  function participantId() {
    for (var k = 0; k < C.participant_parameters.length; k++) {
      var value = query.get(C.participant_parameters[k]);
      if (value) {
        return { id: value, source: "url:" + C.participant_parameters[k] };
      }
    }
    if (window.jatos && window.jatos.workerId) {
      return { id: "jatos-" + window.jatos.workerId, source: "jatos" };
    }
    var bytes = new Uint8Array(5);
    window.crypto.getRandomValues(bytes);
    var hex = Array.prototype.map.call(bytes, function (b) { return ("0" + b.toString(16)).slice(-2); }).join("");
    return { id: "P-" + hex, source: "random" };
  }

  function text(html) {
    return '<div class="hlstudy-text">' + html + "</div>";
  }

  /* A value put into HTML (text or a quoted attribute): every character that could end it
   * escaped, so a file name or an item key stays a value. */
  var ENTITIES = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;", "`": "&#96;" };
  function escapeHtml(value) {
    return String(value).replace(/[&<>"'`]/g, function (c) { return ENTITIES[c]; });
  }

  /* The address of a stimulus file in the stimulus folder (the name as one path segment). */
  function stimulusUrl(file) {
    return C.stimulus_folder + encodeURIComponent(file);
  }

  /* Progress kept on this computer as the participant goes (one entry per participant): a
   * session that stops half way leaves its data, which ?recover=1 downloads. */
  var STORE = "hlstudy:" + C.name + ":";
  function storage() {
    try { return window.localStorage; } catch (e) { return null; }  /* off in some private modes */
  }
  function fileName(id, suffix) {
    return C.file_prefix + String(id).replace(/[^A-Za-z0-9._-]/g, "_") + suffix + ".csv";
  }

  /* ?recover=1: every stopped session kept here, downloaded as a CSV of its own (marked
   * session_complete false, which `hlstudy cohort add` counts), then removed from the store. */
  function recover() {
    var store = storage();
    var keys = [];
    for (var k = 0; store && k < store.length; k++) {
      if (store.key(k).indexOf(STORE) === 0) { keys.push(store.key(k)); }
    }
    keys.forEach(function (key) {
      var blob = new Blob([store.getItem(key)], { type: "text/csv" });
      var link = document.createElement("a");
      link.href = URL.createObjectURL(blob);
      link.download = fileName(key.slice(STORE.length), "_stopped");
      document.body.appendChild(link);
      link.click();
      store.removeItem(key);
    });
    document.body.innerHTML = '<div class="hlstudy-text"><p id="hlstudy-recovered">' + keys.length +
      (keys.length === 1 ? " stopped session" : " stopped sessions") + " downloaded from this browser.</p></div>";
  }

  function run() {
    var who = participantId();
    var saving = null;
    var consented = false;  /* nothing is kept, anywhere, before the participant agrees */
    /* after every trial: the data so far go to JATOS (replacing the last copy) or to this
     * browser's storage, so that a session that stops is not lost */
    function keepProgress() {
      if (!consented) { return; }
      var csv = jsPsych.data.get().csv();
      if (window.jatos && typeof window.jatos.submitResultData === "function") {
        saving = Promise.resolve(saving).then(function () { return window.jatos.submitResultData(csv); });
        return;
      }
      var store = storage();
      if (store) {
        try { store.setItem(STORE + who.id, csv); } catch (e) { /* full: the final save still runs */ }
      }
    }
    var jsPsych = jsPsychModule.initJsPsych({ on_data_update: keepProgress });
    var forcedChoice = C.task === "forced-choice";
    var choiceById = {};
    (C.choice_stimuli || []).forEach(function (item) { choiceById[item.id] = item; });
    var order = forcedChoice ? trialOrder(who.id, C.choice_stimuli.map(function (item) { return item.id; }))
      : trialOrder(who.id, C.characters);
    var showing = 0;
    var pavlovia = typeof window.jsPsychPavlovia !== "undefined";  /* the lab added Pavlovia's plugin */
    jsPsych.data.addProperties({
      participant: who.id,
      participant_source: who.source,
      experiment: C.name,
      built_with: C.built_with,
      slider_min: C.slider.min,
      slider_max: C.slider.max,
      session_complete: false
    });

    /* Every stimulus is fetched once while the participant reads the instructions, so that a
     * drawing never waits for the network (a GIF shown while it loads would play slower than
     * the robot moved).  Each showing gets a fresh object address, so the drawing starts again
     * from its first frame.  Opened as a file (file://) the browser cannot fetch: the files
     * are then shown from the folder, with a fresh address per showing too. */
    var preloaded = {};
    var shownUrl = null;
    function preload(onProgress) {
      var files = C.characters.map(function (c) { return C.stimuli[c].file; })
        .concat(C.practice.map(function (p) { return p.file; }))
        .concat((C.choice_stimuli || []).filter(function (item) { return item.source !== "robot"; })
          .map(function (item) { return item.file; }));
      if (window.location.protocol === "file:" || typeof window.fetch !== "function") {
        return Promise.resolve("from the folder");
      }
      var done = 0;
      return Promise.all(files.map(function (file) {
        return fetch(stimulusUrl(file)).then(function (response) {
          if (!response.ok) { throw new Error(file + ": HTTP " + response.status); }
          return response.blob();
        }).then(function (blob) {
          preloaded[file] = blob;
          done += 1;
          onProgress(done, files.length);
        });
      })).then(function () { return "preloaded"; }, function () {
        preloaded = {};
        return "from the folder";
      });
    }

    /* what a trial shows: a rated character's stimulus, or a practice stimulus (never rated) */
    function ratedStimulus(character) {
      return { file: C.stimuli[character].file, duration_ms: C.stimuli[character].duration_ms,
               data: { character: character } };
    }
    function practiceStimulus(item) {
      return { file: item.file, duration_ms: item.duration_ms, data: { practice_stimulus: item.id } };
    }

    function stimulusHtml(stimulus) {
      var file = stimulus.file;
      showing += 1;
      if (shownUrl) { URL.revokeObjectURL(shownUrl); shownUrl = null; }
      var src;
      if (preloaded[file]) {
        src = shownUrl = URL.createObjectURL(preloaded[file]);
      } else {
        src = stimulusUrl(file) + "?showing=" + showing;
      }
      var size = String(Number(C.size_px));
      var attributes = ' src="' + escapeHtml(src) + '" data-file="' + escapeHtml(file) + '" width="' + size +
        '" height="' + size + '"';
      if (C.format === "gif") {
        return '<img class="hlstudy-stimulus"' + attributes + ' alt="">';
      }
      return '<video class="hlstudy-stimulus"' + attributes + " autoplay muted playsinline></video>";
    }

    /* The line under a trial's button(s) that says what it waits for (read out by screen readers). */
    function hintAfter(element) {
      var hint = document.createElement("p");
      hint.id = "hlstudy-hint";
      hint.className = "hlstudy-hint";
      hint.setAttribute("aria-live", "polite");
      element.parentNode.insertBefore(hint, element.nextSibling);
      return hint;
    }

    function ratingTrial(stimulus, phase, position, count) {
      var counter = (phase === "practice" ? C.texts.practice_counter : C.texts.rating_counter)
        .replace("{n}", position).replace("{total}", count);
      var data = { phase: phase, trial_order: position };
      Object.keys(stimulus.data).forEach(function (key) { data[key] = stimulus.data[key]; });
      return {
        type: jsPsychHtmlSliderResponse,
        stimulus: function () { return stimulusHtml(stimulus); },
        labels: C.slider.labels,
        min: C.slider.min,
        max: C.slider.max,
        step: C.slider.step,
        slider_start: C.slider.start,
        slider_width: C.slider.width_px,
        require_movement: true,
        button_label: C.texts.continue,
        prompt: '<p class="hlstudy-question">' + C.texts.question + '</p><p class="hlstudy-phase">' + counter + "</p>",
        data: data,
        on_load: function () {
          /* Continue waits until the slider has been moved and, unless the build said
           * --no-wait-for-drawing, until the drawing has played to its end (the rating is of the
           * motion and of the whole character); a hint under it says what it waits for.
           * Runs after the plugin's own handlers. */
          var slider = document.getElementById("jspsych-html-slider-response-response");
          var button = document.getElementById("jspsych-html-slider-response-next");
          var hint = hintAfter(button);
          var moved = false;
          var drawn = !C.wait_for_drawing;
          var update = function () {
            button.disabled = !(moved && drawn);
            hint.textContent = !drawn ? C.texts.wait_drawing : (!moved ? C.texts.wait_slider : "");
            button.title = hint.textContent;
          };
          ["mousedown", "touchstart", "change", "input"].forEach(function (event) {
            slider.addEventListener(event, function () { moved = true; update(); });
          });
          update();
          if (!drawn) {
            jsPsych.pluginAPI.setTimeout(function () { drawn = true; update(); }, stimulus.duration_ms);
          }
        },
        on_finish: function (data) {
          /* the file shown, not the page's one-off address of its bytes */
          data.stimulus = C.stimulus_folder + stimulus.file;
        }
      };
    }

    /* A forced-choice trial: the drawing, "human or robot?", two buttons that wait (unless
     * --no-wait-for-drawing) until it has played; the answer is recorded as a word. */
    function choiceStimulus(item) {
      return { file: item.file, duration_ms: item.duration_ms,
               data: { stimulus_id: item.id, character: item.character, source: item.source } };
    }
    function choiceTrial(stimulus, phase, position, count) {
      var counter = (phase === "practice" ? C.texts.practice_counter : C.texts.choice_counter)
        .replace("{n}", position).replace("{total}", count);
      var data = { phase: phase === "practice" ? "practice" : "choice", trial_order: position };
      Object.keys(stimulus.data).forEach(function (key) { data[key] = stimulus.data[key]; });
      return {
        type: jsPsychHtmlButtonResponse,
        stimulus: function () { return stimulusHtml(stimulus); },
        choices: [C.texts.human_label, C.texts.robot_label],
        prompt: '<p class="hlstudy-question">' + C.texts.choice_question + '</p><p class="hlstudy-phase">' + counter +
          "</p>",
        data: data,
        on_load: function () {
          var buttons = Array.prototype.slice.call(document.querySelectorAll(".jspsych-btn"));
          var hint = hintAfter(document.getElementById("jspsych-html-button-response-btngroup"));
          var update = function (drawn) {
            buttons.forEach(function (b) { b.disabled = !drawn; b.title = drawn ? "" : C.texts.wait_choice; });
            hint.textContent = drawn ? "" : C.texts.wait_choice;
          };
          update(!C.wait_for_drawing);
          if (C.wait_for_drawing) {
            jsPsych.pluginAPI.setTimeout(function () { update(true); }, stimulus.duration_ms);
          }
        },
        on_finish: function (data) {
          data.stimulus = C.stimulus_folder + stimulus.file;
          data.answer = data.response === 0 ? "human" : (data.response === 1 ? "robot" : "");
        }
      };
    }
    function confidenceTrial(item, position) {
      return {
        type: jsPsychHtmlSliderResponse,
        stimulus: '<p class="hlstudy-question">' + C.texts.confidence_question + "</p>",
        labels: C.confidence.labels,
        min: C.confidence.min,
        max: C.confidence.max,
        step: C.confidence.step,
        slider_start: C.confidence.start,
        slider_width: C.confidence.width_px,
        require_movement: true,
        button_label: C.texts.continue,
        data: { phase: "confidence", trial_order: position, stimulus_id: item.id, character: item.character,
                source: item.source, confidence_min: C.confidence.min, confidence_max: C.confidence.max },
        on_load: function () {
          var slider = document.getElementById("jspsych-html-slider-response-response");
          var button = document.getElementById("jspsych-html-slider-response-next");
          var hint = hintAfter(button);
          hint.textContent = C.texts.wait_confidence;
          ["mousedown", "touchstart", "change", "input"].forEach(function (event) {
            slider.addEventListener(event, function () { hint.textContent = ""; });
          });
        },
        on_finish: function (data) { data.stimulus = "confidence"; }
      };
    }

    function save() {
      jsPsych.data.addProperties({ session_complete: true });  /* every row: this session reached the end */
      var csv = jsPsych.data.get().csv();
      if (window.jatos && typeof window.jatos.endStudy === "function") {
        /* JATOS stores the CSV with the study result (after any progress copy still on its way) */
        return Promise.resolve(saving).then(function () { return window.jatos.endStudy(csv); });
      }
      if (pavlovia) {
        return null;  /* the Pavlovia finish trial just before has stored it */
      }
      jsPsych.data.get().localSave("csv", fileName(who.id, ""));
      var store = storage();
      if (store) { store.removeItem(STORE + who.id); }  /* saved whole: nothing to recover */
      return null;
    }

    var timeline = [];
    if (pavlovia) {
      timeline.push({ type: window.jsPsychPavlovia, command: "init", data: { phase: "host" } });
    }
    timeline.push({
      type: jsPsychHtmlButtonResponse,
      stimulus: text(C.texts.consent),
      choices: [C.texts.agree, C.texts.decline],
      data: { phase: "consent" },
      on_finish: function (data) {
        data.stimulus = "consent";  /* the text (with the lab's contact address) stays out of the data */
        consented = data.response === 0;
        if (data.response !== 0) {
          jsPsych.abortExperiment(text(C.texts.declined));  /* nothing is saved without consent */
        }
      }
    });
    var loading = null;
    timeline.push({
      type: jsPsychHtmlButtonResponse,
      stimulus: text(C.texts.instructions) + '<p id="hlstudy-loading" class="hlstudy-phase"></p>',
      choices: [C.practice.length ? C.texts.start_practice : C.texts.start_rating],
      data: { phase: "instructions" },
      on_finish: function (data) { data.stimulus = "instructions"; },
      on_load: function () {
        /* the start button waits for the stimuli */
        var button = document.querySelector(".jspsych-btn");
        var status = document.getElementById("hlstudy-loading");
        button.disabled = true;
        loading = loading || preload(function (done, total) {
          status.textContent = C.texts.loading.replace("{n}", done).replace("{total}", total);
        });
        loading.then(function (how) {
          jsPsych.data.addProperties({ stimuli_shown: how });
          status.textContent = "";
          button.disabled = false;
        });
      }
    });
    if (C.practice.length) {
      C.practice.forEach(function (item, k) {
        timeline.push(forcedChoice ? choiceTrial(practiceStimulus(item), "practice", k + 1, C.practice.length)
          : ratingTrial(practiceStimulus(item), "practice", k + 1, C.practice.length));
      });
      timeline.push({
        type: jsPsychHtmlButtonResponse,
        stimulus: text(C.texts.practice_done),
        choices: [C.texts.start_rating],
        data: { phase: "instructions" },
        on_finish: function (data) { data.stimulus = "practice done"; }
      });
    }
    order.forEach(function (key, k) {
      if (!forcedChoice) {
        timeline.push(ratingTrial(ratedStimulus(key), "rating", k + 1, order.length));
        return;
      }
      timeline.push(choiceTrial(choiceStimulus(choiceById[key]), "choice", k + 1, order.length));
      if (C.confidence) { timeline.push(confidenceTrial(choiceById[key], k + 1)); }
    });
    C.questionnaire.forEach(function (page) {
      timeline.push({
        type: jsPsychSurveyLikert,
        preamble: text(page.preamble),
        questions: page.items.map(function (item) {
          /* the plugin puts the name into an attribute as it is: escaped here, the browser reads
           * it back (and jsPsych records the answer) under the codebook's own key */
          return { prompt: item.prompt, labels: item.anchors, name: escapeHtml(item.item), required: true };
        }),
        button_label: C.texts.continue,
        data: { phase: "questionnaire", table: page.table }
      });
    });
    if (C.demographics) {
      timeline.push({
        type: jsPsychSurveyHtmlForm,
        preamble: text(C.demographics.preamble),
        html: C.demographics.html,
        button_label: C.texts.continue,
        data: { phase: "questionnaire", table: "demographics" }
      });
    }
    if (pavlovia) {
      timeline.push({ type: window.jsPsychPavlovia, command: "finish", participantId: who.id,
                      data: { phase: "host" } });
    }
    timeline.push({
      type: jsPsychHtmlButtonResponse,
      on_start: save,
      stimulus: text(C.texts.thanks),
      choices: [],
      data: { phase: "end" }
    });
    jsPsych.run(timeline);
  }

  window.hlstudyTrialOrder = trialOrder;  /* for checking an order in the browser's console */
  if (query.get("recover")) {
    if (document.readyState === "loading") {  /* the script runs in <head>: wait for the body */
      document.addEventListener("DOMContentLoaded", recover);
    } else {
      recover();
    }
  } else if (window.jatos && typeof window.jatos.onLoad === "function") {
    window.jatos.onLoad(run);
  } else {
    run();
  }
})();
